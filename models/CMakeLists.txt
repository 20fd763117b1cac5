# The models layer: units, shaping filters, IMU and INS error models, augmentation, YAML model
# files, trajectories. Sees core and solvers.
# UNITY_ALONE: sources whose anonymous-namespace helpers clash with another's in a unity batch.
covprop_add_layer(models BELOW core solvers LIBRARIES yaml-cpp UNITY_ALONE ins_error_model.cpp)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
