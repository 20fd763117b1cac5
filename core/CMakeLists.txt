# The core layer: matrix types, input errors, cancellation, block-sparse matrices, state layout,
# LinearModel, structure analysis, extended precision, Matrix Market files. Depends on no other
# layer.
# UNITY_ALONE: sources whose anonymous-namespace helpers clash with another's in a unity batch.
covprop_add_layer(core LIBRARIES TBB::tbb UNITY_ALONE matrix_market.cpp)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
