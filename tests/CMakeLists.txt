add_executable(agglo_tests
  test_contact_laws.cpp
  test_parallel_bond.cpp
  test_conservation.cpp
)
target_link_libraries(agglo_tests PRIVATE agglo_engine GTest::gtest GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(agglo_tests DISCOVERY_TIMEOUT 60)
