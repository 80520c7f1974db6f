foreach(example 00_quickstart 01_modal_limits 02_brake_plan)
  add_executable(example_${example} ${example}.cpp)
  target_link_libraries(example_${example} PRIVATE modalbrake)
  if(MODALBRAKE_BUILD_TESTS)
    add_test(NAME example_${example} COMMAND example_${example})
  endif()
endforeach()

# The 1 kHz loop with the model-checked stop: needs the Pinocchio model and the Panda URDF
# of example-robot-data (src/pinocchio finds it).
if(TARGET modalbrake_pinocchio)
  add_executable(example_03_control_loop 03_control_loop.cpp)
  target_link_libraries(example_03_control_loop PRIVATE modalbrake modalbrake_pinocchio)
  if(MODALBRAKE_BUILD_TESTS AND MODALBRAKE_PANDA_URDF)
    add_test(NAME example_03_control_loop COMMAND example_03_control_loop ${MODALBRAKE_PANDA_URDF})
  endif()
endif()
