target_sources(covprop PRIVATE
  src/lyapunov.cpp
  src/schur.cpp
  src/triangular.cpp
  src/bartels_stewart.cpp
  src/hammarling.cpp
  src/iterative.cpp
  src/condition.cpp
  src/discretization.cpp src/propagation.cpp
)
target_include_directories(covprop PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
