# Executables: the only place where core and platform are wired together.
find_package(CLI11 REQUIRED)

# `signloc` — the command-line tool. Every subcommand lives in commands/<name>.cpp and is listed
# once in commands/registry.cpp.
file(GLOB SIGNLOC_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/signloc/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/signloc/commands/*.cpp)
add_executable(signloc ${SIGNLOC_TOOL_SOURCES})
target_include_directories(signloc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/signloc)
target_link_libraries(signloc PRIVATE signloc_platform signloc_core CLI11::CLI11 signloc_warnings)
# simulate / localize / render / train / bench use the simulator; defaults point into data/.
target_link_libraries(signloc PRIVATE signloc_sim)
target_compile_definitions(signloc PRIVATE SIGNLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
signloc_unity_build(signloc)

# `signlocd` — the onboard daemon.
file(GLOB SIGNLOCD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/signlocd/*.cpp)
add_executable(signlocd ${SIGNLOCD_SOURCES})
signloc_unity_build(signlocd)
target_link_libraries(signlocd PRIVATE signloc_platform signloc_platform_config signloc_core
                      CLI11::CLI11 signloc_warnings)
if(TARGET signloc_platform_libcamera)
  target_link_libraries(signlocd PRIVATE signloc_platform_libcamera)
endif()
# systemd unit and the example configuration (the unit reads /etc/signloc/onboard.yaml).
install(FILES signlocd/signlocd.service DESTINATION lib/systemd/system)
install(FILES signlocd/onboard.yaml DESTINATION ${CMAKE_INSTALL_DATADIR}/signloc)

install(TARGETS signloc signlocd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
