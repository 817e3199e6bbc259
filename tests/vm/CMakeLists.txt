# Kernel-driver VM tests (label `vm`): a static probe built from the project's own platform code
# is booted as the init payload of Debian's kernel under QEMU (TCG):
#   vm_vivid_camera     x86-64 builds: V4L2 backend on the vivid driver (formats, unplug, reopen)
#   vm_vimc_libcamera   x86-64 builds with libcamera: libcamera backend on vimc (out-of-tree
#                       module), through libcamera's Vimc pipeline handler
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
# Everything the VM tests boot (scripts/test-vm builds this target only).
add_custom_target(signloc_vm_payloads DEPENDS signloc_vm_probe)

set(SIGNLOC_VM_ENV "SIGNLOC_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  set(SIGNLOC_VM_DAEMON "")
  if(SIGNLOC_BUILD_FIRMWARE)
    set(SIGNLOC_VM_DAEMON $<TARGET_FILE:signlocd>)  # also run signlocd live on vivid
    add_dependencies(signloc_vm_payloads signlocd)
  endif()
  add_test(NAME vm_vivid_camera
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-vivid.sh $<TARGET_FILE:signloc_vm_probe>
                   ${CMAKE_CURRENT_BINARY_DIR}/vivid ${SIGNLOC_VM_DAEMON})
  set_tests_properties(vm_vivid_camera PROPERTIES LABELS vm SKIP_RETURN_CODE 77 TIMEOUT 240
                       ENVIRONMENT "${SIGNLOC_VM_ENV}")
  if(TARGET signloc_platform_libcamera AND TARGET signloc_localizer)
    # libcamera's Vimc pipeline handler on vimc (dynamically linked: libcamera has no static
    # library; run-vimc.sh copies the shared libraries and the vimc IPA into the guest).
    add_executable(signloc_vm_libcamera_probe libcamera/vm_libcamera_probe.cpp)
    target_link_libraries(signloc_vm_libcamera_probe PRIVATE signloc_platform_libcamera
                          signloc_localizer signloc_core signloc_warnings)
    add_dependencies(signloc_vm_payloads signloc_vm_libcamera_probe)
    add_test(NAME vm_vimc_libcamera
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-vimc.sh $<TARGET_FILE:signloc_vm_probe>
                     $<TARGET_FILE:signloc_vm_libcamera_probe> ${CMAKE_CURRENT_BINARY_DIR}/vimc)
    set_tests_properties(vm_vimc_libcamera PROPERTIES LABELS vm SKIP_RETURN_CODE 77 TIMEOUT 240
                         ENVIRONMENT "${SIGNLOC_VM_ENV}")
  endif()
else()
  add_test(NAME vm_pl061_encoders
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-pl061.sh $<TARGET_FILE:signloc_vm_probe>
                   ${CMAKE_CURRENT_BINARY_DIR}/pl061)
  set_tests_properties(vm_pl061_encoders PROPERTIES LABELS vm SKIP_RETURN_CODE 77 TIMEOUT 240
                       ENVIRONMENT "${SIGNLOC_VM_ENV}")
endif()
