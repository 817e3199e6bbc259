# Executables: the only place where core and platform are wired together.
find_package(CLI11 REQUIRED)

# `signloc` — the command-line tool. Every subcommand lives in commands/<name>.cpp and is listed
# once in commands/registry.cpp.
file(GLOB SIGNLOC_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/signloc/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/signloc/commands/*.cpp)
add_executable(signloc ${SIGNLOC_TOOL_SOURCES})
target_include_directories(signloc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/signloc)
target_link_libraries(signloc PRIVATE signloc_platform signloc_core CLI11::CLI11 signloc_warnings)
# render / train / bench use the simulator; defaults point into the source tree's data/.
target_link_libraries(signloc PRIVATE signloc_sim)
target_compile_definitions(signloc PRIVATE SIGNLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# `signlocd` — the onboard daemon.
file(GLOB SIGNLOCD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/signlocd/*.cpp)
add_executable(signlocd ${SIGNLOCD_SOURCES})
target_link_libraries(signlocd PRIVATE signloc_platform signloc_core CLI11::CLI11 signloc_warnings)

install(TARGETS signloc signlocd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
