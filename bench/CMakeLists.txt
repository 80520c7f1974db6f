# C++ benchmark of the modal decomposition and modal limits. Run it through
# python -m bench.modal_limits, which writes the states file and adds the SciPy comparison.
add_executable(bench_modal_limits bench_modal_limits.cpp)
target_link_libraries(bench_modal_limits PRIVATE modalbrake)
target_compile_options(bench_modal_limits PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

# C++ benchmark of the whole braking plan. Run it through python -m bench.planner, which writes
# the states file and adds Ruckig's velocity-interface stop for reference.
add_executable(bench_planner bench_planner.cpp)
target_link_libraries(bench_planner PRIVATE modalbrake)
target_compile_options(bench_planner PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

# C++ benchmark of the model-checked critical stop (Pinocchio at every instant of every
# pass). Run it through python -m bench.model_stop, which adds the Python timings and Ruckig.
if(TARGET modalbrake_pinocchio)
  add_executable(bench_model_stop bench_model_stop.cpp)
  target_link_libraries(bench_model_stop PRIVATE modalbrake modalbrake_pinocchio)
endif()
