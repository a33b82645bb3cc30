# agglo_validation: measured data, their comparison with the simulation, the cause tests and
# the fits of the model extensions (`agglo validate`), and the calibration of the micro-parameters
# (`agglo calibrate`): both fit the model to data.
add_library(agglo_validation src/measurements.cpp src/validation.cpp src/in_process.cpp src/calibration.cpp src/ensemble.cpp
            src/breakage.cpp src/impact_calibration.cpp)
target_include_directories(agglo_validation PUBLIC include)
target_link_libraries(agglo_validation PUBLIC agglo_cases)
