# version, git commit and build type of this build (agglo --version, every output's provenance)
set(AGGLO_BUILD_INFO ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp)
add_custom_target(agglo_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${AGGLO_BUILD_INFO} -DVERSION=${PROJECT_VERSION}
          -DBUILD_TYPE=${CMAKE_BUILD_TYPE} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${AGGLO_BUILD_INFO}
  COMMENT "agglo build info")

add_library(agglo_engine
  ${AGGLO_BUILD_INFO}
  src/provenance.cpp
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
add_dependencies(agglo_engine agglo_build_info)
target_include_directories(agglo_engine PUBLIC include)
target_link_libraries(agglo_engine
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE PkgConfig::TOMLPP ${HDF5_C_LIBRARIES} CGAL::CGAL)
target_include_directories(agglo_engine PRIVATE ${HDF5_C_INCLUDE_DIRS})
