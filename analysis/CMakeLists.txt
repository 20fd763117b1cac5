# The analysis layer: the covariance-analysis loop, error budget, Monte Carlo, PSD and
# autocorrelation, steady state of a model. Sees every layer below it.
# UNITY_ALONE: sources whose anonymous-namespace helpers clash with another's in a unity batch.
covprop_add_layer(analysis BELOW core solvers models LIBRARIES TBB::tbb
  UNITY_ALONE filter_steady_state.cpp spectral_estimation.cpp)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
