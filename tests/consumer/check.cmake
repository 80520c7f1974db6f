# ctest driver: installs the build tree into a fresh prefix, then configures, builds
# and runs the consumer project against that prefix alone (plus Eigen's).
# -D: BUILD_DIR (the modalbrake build), SOURCE_DIR (tests/consumer), WORK_DIR,
# PREFIX_PATH (where Eigen is, '|'-separated), GENERATOR, EXPECT_PINOCCHIO (whether
# modalbrake::pinocchio was built, so must be installed).
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")
# Through the environment: a list in an execute_process argument would be split.
string(REPLACE "|" ":" prefix_path "${PREFIX_PATH}")
set(ENV{CMAKE_PREFIX_PATH} "${prefix}:${prefix_path}")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE code)
  if(NOT code EQUAL 0)
    message(FATAL_ERROR "failed (${code}): ${ARGN}")
  endif()
endfunction()

run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
run(${CMAKE_COMMAND} -S "${SOURCE_DIR}" -B "${WORK_DIR}/build" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=Release
    -DMODALBRAKE_EXPECT_PINOCCHIO=${EXPECT_PINOCCHIO})
run(${CMAKE_COMMAND} --build "${WORK_DIR}/build")
run("${WORK_DIR}/build/consumer")
if(EXPECT_PINOCCHIO)
  run("${WORK_DIR}/build/consumer_pinocchio")
endif()
