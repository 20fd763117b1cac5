# The solvers layer: Lyapunov/Stein (dense, block-triangular, low-rank), discretization,
# propagation kernels, predict/update. Sees core only.
covprop_add_layer(solvers BELOW core
  LIBRARIES LAPACK::LAPACK TBB::tbb SuiteSparse::CHOLMOD SuiteSparse::UMFPACK SuiteSparse::BTF
            SuiteSparse::AMD
  # Sources whose anonymous-namespace helpers clash with another's in a unity batch.
  UNITY_ALONE block_triangular_solver.cpp diagonal_tail_kernel.cpp discretization.cpp
              hammarling.cpp iterative.cpp low_rank_riccati.cpp riccati.cpp)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
