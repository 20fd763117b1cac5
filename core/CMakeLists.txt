# Library sources of core/: every src/*.cpp and src/models/*.cpp (globbed, so that engineers
# adding units never edit this file at the same time).
file(GLOB COVPROP_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/models/*.cpp)
target_sources(covprop PRIVATE ${COVPROP_CORE_SOURCES})
target_include_directories(covprop PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
