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
  test_model_pass.cpp
  test_gate.cpp
  test_path_stop.cpp)
find_package(Threads REQUIRED)
target_link_libraries(modalbrake_tests PRIVATE modalbrake GTest::gtest Threads::Threads)

# The no-allocation test needs Eigen's malloc guard compiled in, so it is its own binary.
add_executable(modalbrake_no_alloc_tests test_main.cpp test_no_alloc.cpp)
target_compile_definitions(modalbrake_no_alloc_tests PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_link_options(modalbrake_no_alloc_tests PRIVATE -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc)
target_link_libraries(modalbrake_no_alloc_tests PRIVATE modalbrake GTest::gtest)

# The Pinocchio model, where it is built (its own binary: it links libpinocchio).
if(TARGET modalbrake_pinocchio AND MODALBRAKE_PANDA_URDF)
  add_executable(modalbrake_pinocchio_tests test_main.cpp test_pinocchio_model.cpp)
  target_compile_definitions(modalbrake_pinocchio_tests PRIVATE MODALBRAKE_PANDA_URDF="${MODALBRAKE_PANDA_URDF}")
  target_link_libraries(modalbrake_pinocchio_tests PRIVATE modalbrake_pinocchio GTest::gtest)
endif()

# The planners' fuzz driver, built by tests/sanitize.sh (not part of the default build).
add_executable(modalbrake_fuzz EXCLUDE_FROM_ALL fuzz_planners.cpp)
target_link_libraries(modalbrake_fuzz PRIVATE modalbrake)

include(GoogleTest)
gtest_discover_tests(modalbrake_tests)
gtest_discover_tests(modalbrake_no_alloc_tests)
if(TARGET modalbrake_pinocchio_tests)
  gtest_discover_tests(modalbrake_pinocchio_tests)
endif()

# The installed package as an outside C++ project uses it (find_package, link, run).
string(REPLACE ";" "|" _prefix_path "${CMAKE_PREFIX_PATH}")
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/tests/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer "-DPREFIX_PATH=${_prefix_path}"
          "-DGENERATOR=${CMAKE_GENERATOR}"
          "-DEXPECT_PINOCCHIO=$<TARGET_EXISTS:modalbrake_pinocchio>" -P ${PROJECT_SOURCE_DIR}/tests/consumer/check.cmake)
