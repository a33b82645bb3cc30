add_library(agglo_engine
  src/particles.cpp
  src/material.cpp
  src/strength.cpp
  src/bonds.cpp
  src/neighbours.cpp
  src/simulation.cpp
  src/particles_csv.cpp
  src/case_config.cpp
  src/series_h5.cpp
  src/series_reader.cpp
  src/json.cpp
  src/impact_case.cpp
  src/lab_test.cpp
  src/calibration.cpp
  src/shapes.cpp
  src/packing.cpp
  src/specimen.cpp
  src/vtk_frames.cpp
  src/vtu_reader.cpp
  src/lattice.cpp
  src/process.cpp
)
target_include_directories(agglo_engine PUBLIC include)
target_link_libraries(agglo_engine
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE PkgConfig::TOMLPP ${HDF5_C_LIBRARIES} CGAL::CGAL)
target_include_directories(agglo_engine PRIVATE ${HDF5_C_INCLUDE_DIRS})
