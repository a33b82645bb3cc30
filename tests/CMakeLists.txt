add_executable(agglo_tests
  test_contact_laws.cpp
  test_parallel_bond.cpp
  test_conservation.cpp
  test_input.cpp
  test_fragments.cpp
  test_extensions.cpp
  test_energy_budget.cpp
  test_bond_laws.cpp
  test_contact_law_conformance.cpp
  test_restart.cpp
)
target_link_libraries(agglo_tests PRIVATE agglo_engine agglo_fragments GTest::gtest GTest::gtest_main)
include(GoogleTest)

# The specimen tests share their packed shapes (each packed once per process), so they run as
# one process: one ctest entry.
add_executable(agglo_specimen_tests test_specimen.cpp)
target_link_libraries(agglo_specimen_tests PRIVATE agglo_engine GTest::gtest GTest::gtest_main)
add_test(NAME specimen_tests COMMAND agglo_specimen_tests)
set_tests_properties(specimen_tests PROPERTIES TIMEOUT 900)
# The genesis tests pack their own specimens (P&C's genesis, the settled agglomerate): apart from
# the specimen tests, so the two run side by side. About 2 minutes alone, 9 beside the specimen
# tests on two cores (the 12 mm sphere's box of 8,000 spheres brought to its isotropic stress).
add_executable(agglo_genesis_tests test_genesis.cpp)
target_link_libraries(agglo_genesis_tests PRIVATE agglo_engine GTest::gtest GTest::gtest_main)
add_test(NAME genesis_tests COMMAND agglo_genesis_tests)
set_tests_properties(genesis_tests PROPERTIES TIMEOUT 1500)
# The replicate statistics and the impact calibration's fit (fast, no simulation).
add_executable(agglo_ensemble_tests test_ensemble.cpp test_impact_calibration.cpp)
target_link_libraries(agglo_ensemble_tests PRIVATE agglo_validation GTest::gtest GTest::gtest_main)
gtest_discover_tests(agglo_ensemble_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES)
# The laboratory-test and calibration tests share their small packed cylinders: one process.
add_executable(agglo_lab_tests test_lab.cpp)
target_link_libraries(agglo_lab_tests PRIVATE agglo_validation agglo_engine GTest::gtest GTest::gtest_main)
add_test(NAME lab_tests COMMAND agglo_lab_tests)
set_tests_properties(lab_tests PROPERTIES TIMEOUT 600)
# The validation tests (the hidden-effect tests among them) share their packed specimens within a
# process; two processes (the hidden effects made on independent packings need repeats and seeds:
# minutes each) so that ctest -j2 runs them side by side.
add_executable(agglo_validation_tests test_validation.cpp)
target_link_libraries(agglo_validation_tests PRIVATE agglo_validation agglo_engine GTest::gtest GTest::gtest_main)
target_compile_definitions(agglo_validation_tests PRIVATE AGGLO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set(validation_split "HiddenEffect.Rate*:HiddenEffect.Rolling*:HiddenEffect.ALevel*")
add_test(NAME validation_tests COMMAND agglo_validation_tests --gtest_filter=-${validation_split})
add_test(NAME validation_tests_2 COMMAND agglo_validation_tests --gtest_filter=${validation_split})
# one thread: the specimens are small, and spinning OpenMP threads crawl on a loaded machine
set_tests_properties(validation_tests validation_tests_2 PROPERTIES TIMEOUT 1500 ENVIRONMENT "OMP_NUM_THREADS=1")
# `agglo validate` on impact data (child processes): a hidden rate effect named, null data not
add_test(NAME cli_validation_impact COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_validation_impact.py -v)
set_tests_properties(cli_validation_impact PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>" TIMEOUT 1500)
gtest_discover_tests(agglo_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES)

add_test(NAME cli_end_to_end COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_cli.py -v)
set_tests_properties(cli_end_to_end PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>" TIMEOUT 1500)

# Rendering runs off screen with no display: DISPLAY is removed from the environment.
add_executable(agglo_render_tests test_render.cpp)
target_link_libraries(agglo_render_tests PRIVATE agglo_render agglo_engine GTest::gtest)
gtest_discover_tests(agglo_render_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES
  PROPERTIES ENVIRONMENT_MODIFICATION "DISPLAY=unset:")

# meshio, VTK's reader and Debian's ParaView read the frames (the ParaView tests skip without it)
add_test(NAME cli_readers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_readers.py -v)
set_tests_properties(cli_readers PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>" TIMEOUT 300)

# Bad input, a full disk, SIGKILL and busy folders: every run either works or exits 2/5, never hangs
add_test(NAME cli_robustness COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_robustness.py -v)
set_tests_properties(cli_robustness PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>" TIMEOUT 600)

# Checkpoints and restarts: a run stopped by SIGTERM, continued in place and into a new folder, is
# bit-identical to the uninterrupted run; a killed campaign case resumes from its checkpoint
add_test(NAME cli_restart COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_restart.py -v)
set_tests_properties(cli_restart PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>" TIMEOUT 600)

# The Python package (python/agglo) on a real case folder, and its example figure
add_test(NAME python_package COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_python.py -v)
set_tests_properties(python_package PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>" TIMEOUT 300)

# Mutated shipped inputs (cases, materials, particle and measurement CSVs): each runs, or exits 2/3
# with a message, within 30 s on one thread (AGGLO_FUZZ_CASES=N for a longer run)
add_test(NAME cli_fuzz COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_fuzz.py -v)
set_tests_properties(cli_fuzz PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>;OMP_NUM_THREADS=1" TIMEOUT 300)

# The kernel references no TOML, HDF5, VTK or CGAL symbol; rooms include only rooms below them
add_test(NAME engine_rooms COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_rooms.py
  ${CMAKE_SOURCE_DIR} $<TARGET_FILE:agglo_kernel>)

# docs/config.md: the generated [material] tables are current and every accepted key is documented
add_test(NAME config_docs COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_config_docs.py
  $<TARGET_FILE:agglo> ${CMAKE_SOURCE_DIR}/docs/config.md)

# The calibration's impact step: a hidden bond-dashpot ratio recovered from impact data made on
# packings the calibration never sees, within the fit's stated uncertainty; its refusals
add_test(NAME cli_impact_calibration COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_impact_calibration.py -v)
set_tests_properties(cli_impact_calibration PROPERTIES ENVIRONMENT "AGGLO=$<TARGET_FILE:agglo>" TIMEOUT 1500)
