# signloc::sim — simulation for tests, training and the offline demo: the sign renderer and the
# scenario simulator. Outside core: may allocate and use third-party libraries.
file(GLOB_RECURSE SIGNLOC_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(SIGNLOC_SIM_SOURCES)
  add_library(signloc_sim STATIC ${SIGNLOC_SIM_SOURCES})
else()
  add_library(signloc_sim INTERFACE)
endif()
add_library(signloc::sim ALIAS signloc_sim)
if(SIGNLOC_SIM_SOURCES)
  target_include_directories(signloc_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(signloc_sim PUBLIC signloc_platform signloc_core PRIVATE signloc_warnings)
else()
  target_include_directories(signloc_sim INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(signloc_sim INTERFACE signloc_platform signloc_core)
endif()
if(SIGNLOC_SIM_SOURCES)
  # Scenario files are YAML.
  target_link_libraries(signloc_sim PRIVATE signloc::yaml-cpp)
  # Image files (stb) and YAML are read here; core never sees them.
  target_link_libraries(signloc_sim PRIVATE signloc::stb)
endif()
