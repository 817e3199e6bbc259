# Kernel-driver VM tests (label `vm`): a static probe built from the project's own platform code
# is booted as the init payload of Debian's kernel under QEMU (TCG):
#   vm_vivid_camera     x86-64 builds: V4L2 backend on the vivid driver (formats, unplug, reopen)
#   vm_pl061_encoders   aarch64 builds: gpiod encoder backend on the PL061 GPIO of `-M virt`,
#                       inputs driven from the host through QEMU's qtest socket
# They exit 77 (ctest SKIP) with a message when QEMU, busybox or the kernel cache
# (scripts/fetch-kernels) is missing. Not built under sanitizers: ASan cannot link statically.
# Run them with scripts/test-vm (the last stage of scripts/test).
if(SIGNLOC_SANITIZE)
  return()
endif()
if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|aarch64)$")
  return()
endif()

file(GLOB SIGNLOC_VM_PROBE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(signloc_vm_probe ${SIGNLOC_VM_PROBE_SOURCES})
target_link_libraries(signloc_vm_probe PRIVATE signloc_platform_devices signloc_core signloc_warnings)
target_link_options(signloc_vm_probe PRIVATE -static)

set(SIGNLOC_VM_ENV "SIGNLOC_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  set(SIGNLOC_VM_DAEMON "")
  if(SIGNLOC_BUILD_FIRMWARE)
    set(SIGNLOC_VM_DAEMON $<TARGET_FILE:signlocd>)  # also run signlocd live on vivid
  endif()
  add_test(NAME vm_vivid_camera
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-vivid.sh $<TARGET_FILE:signloc_vm_probe>
                   ${CMAKE_CURRENT_BINARY_DIR}/vivid ${SIGNLOC_VM_DAEMON})
  set_tests_properties(vm_vivid_camera PROPERTIES LABELS vm SKIP_RETURN_CODE 77 TIMEOUT 240
                       ENVIRONMENT "${SIGNLOC_VM_ENV}")
else()
  add_test(NAME vm_pl061_encoders
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-pl061.sh $<TARGET_FILE:signloc_vm_probe>
                   ${CMAKE_CURRENT_BINARY_DIR}/pl061)
  set_tests_properties(vm_pl061_encoders PROPERTIES LABELS vm SKIP_RETURN_CODE 77 TIMEOUT 240
                       ENVIRONMENT "${SIGNLOC_VM_ENV}")
endif()
