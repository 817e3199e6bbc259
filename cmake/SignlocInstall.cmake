# Library export: headers, the static core library, a CMake package (signloc::core) and a
# pkg-config file, so that other projects can `find_package(signloc REQUIRED)`.
include(CMakePackageConfigHelpers)

install(DIRECTORY core/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS signloc_core EXPORT signlocTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT signlocTargets NAMESPACE signloc::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/signloc)
configure_package_config_file(cmake/signlocConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/signlocConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/signloc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/signlocConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/signlocConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/signlocConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/signloc)
configure_file(cmake/signloc.pc.in ${CMAKE_CURRENT_BINARY_DIR}/signloc.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/signloc.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
