# The commands that wire the engine to its sinks (run, resume, pack, render, ...): a library, so
# that the CLI and the Python module (python/) run a case the same way.
add_library(agglo_commands STATIC commands.cpp figures.cpp movie.cpp output_folder.cpp process.cpp)
target_include_directories(agglo_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(agglo_commands PUBLIC agglo_engine agglo_fragments agglo_render agglo_validation)

add_executable(agglo main.cpp calibrate.cpp calibrate_impact.cpp campaign.cpp campaign_report.cpp keys.cpp validate.cpp)
target_link_libraries(agglo PRIVATE agglo_commands)
# campaigns over MPI ranks where MPI is installed (libopenmpi-dev); the build works without it
if(MPI_CXX_FOUND)
  target_sources(agglo PRIVATE distribution_mpi.cpp)
  target_link_libraries(agglo PRIVATE MPI::MPI_CXX)
else()
  target_sources(agglo PRIVATE distribution_none.cpp)
endif()
if(TARGET CLI11::CLI11)
  target_link_libraries(agglo PRIVATE CLI11::CLI11)
endif()
