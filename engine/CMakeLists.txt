# The engine's rooms, each its own static library so that the link line enforces the arrows:
#   kernel   <- io <- specimen <- cases
# kernel: particles, bonds, neighbours, walls, the laws, the time step, energy and the run loop;
#         Eigen and OpenMP only (tests/CMakeLists.txt checks it references no TOML, HDF5, VTK or
#         CGAL symbol, and no kernel header includes another room's).
# io:       HDF5 series, VTK frames, CSV particle and agglomerate files, JSON writing and reading
#           (summary files, nlohmann-json), provenance.
# specimen: the six shapes, packing, carving and bonding a specimen (CGAL).
# cases:    the TOML case config, the impact and laboratory scenarios and their summaries.

add_library(agglo_kernel
  kernel/src/particles.cpp
  kernel/src/material.cpp
  kernel/src/strength.cpp
  kernel/src/bonds.cpp
  kernel/src/neighbours.cpp
  kernel/src/simulation.cpp
  kernel/src/bond_laws.cpp
  kernel/src/hertz_restitution.cpp
)
target_include_directories(agglo_kernel PUBLIC kernel/include)
target_link_libraries(agglo_kernel PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)

# version, git commit and build type of this build (agglo --version, every output's provenance)
set(AGGLO_BUILD_INFO ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp)
add_custom_target(agglo_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${AGGLO_BUILD_INFO} -DVERSION=${PROJECT_VERSION}
          -DBUILD_TYPE=${CMAKE_BUILD_TYPE} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${AGGLO_BUILD_INFO}
  COMMENT "agglo build info")

add_library(agglo_io
  ${AGGLO_BUILD_INFO}
  io/src/provenance.cpp
  io/src/json.cpp
  io/src/particles_csv.cpp
  io/src/agglomerate_file.cpp
  io/src/series_h5.cpp
  io/src/series_reader.cpp
  io/src/checkpoint_h5.cpp
  io/src/frame_files.cpp
  io/src/vtk_frames.cpp
  io/src/vtu_reader.cpp
  io/src/summary_file.cpp
  io/src/csv.cpp
  io/src/csv_units.cpp
)
add_dependencies(agglo_io agglo_build_info)
target_include_directories(agglo_io PUBLIC io/include)
target_include_directories(agglo_io PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_link_libraries(agglo_io PUBLIC agglo_kernel PRIVATE ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json)

add_library(agglo_specimen
  specimen/src/shapes.cpp
  specimen/src/lattice.cpp
  specimen/src/packing.cpp
  specimen/src/specimen.cpp
)
target_include_directories(agglo_specimen PUBLIC specimen/include)
target_link_libraries(agglo_specimen PUBLIC agglo_io PRIVATE CGAL::CGAL)

add_library(agglo_cases
  cases/src/case_config.cpp
  cases/src/impact_case.cpp
  cases/src/lab_test.cpp
)
target_include_directories(agglo_cases PUBLIC cases/include)
target_link_libraries(agglo_cases PUBLIC agglo_specimen PRIVATE PkgConfig::TOMLPP)

# the whole engine, for the CLI and the tests
add_library(agglo_engine INTERFACE)
target_link_libraries(agglo_engine INTERFACE agglo_cases)
