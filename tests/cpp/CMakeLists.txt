find_package(GTest REQUIRED)

add_executable(modalbrake_tests
  test_main.cpp
  test_validation.cpp
  test_modal.cpp
  test_modal_limits.cpp
  test_profile.cpp
  test_planner.cpp
  test_prediction.cpp
  test_direct.cpp
  test_small_lp.cpp
  test_critical.cpp
  test_gate.cpp)
find_package(Threads REQUIRED)
target_link_libraries(modalbrake_tests PRIVATE modalbrake GTest::gtest Threads::Threads)

# The no-allocation test needs Eigen's malloc guard compiled in, so it is its own binary.
add_executable(modalbrake_no_alloc_tests test_main.cpp test_no_alloc.cpp)
target_compile_definitions(modalbrake_no_alloc_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_link_options(modalbrake_no_alloc_tests PRIVATE -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc)
target_link_libraries(modalbrake_no_alloc_tests PRIVATE modalbrake GTest::gtest)

# The planners' fuzz driver, built by tests/sanitize.sh (not part of the default build).
add_executable(modalbrake_fuzz EXCLUDE_FROM_ALL fuzz_planners.cpp)
target_link_libraries(modalbrake_fuzz PRIVATE modalbrake)

include(GoogleTest)
gtest_discover_tests(modalbrake_tests)
gtest_discover_tests(modalbrake_no_alloc_tests)
