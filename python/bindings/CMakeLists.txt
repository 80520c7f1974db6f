find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# NOMINSIZE: the planners and the model pass are templates compiled into the bindings,
# and nanobind's default -Os would make every plan from Python slower than from C++.
# NB_DOMAIN: nanobind's state (types, leak reporting) is this package's own, not shared
# with other nanobind extensions in the process.
nanobind_add_module(_core NB_STATIC NOMINSIZE NB_DOMAIN modalbrake
  module.cpp
  bind_result.cpp
  bind_modal_limits.cpp
  bind_planner.cpp
  bind_stop_model.cpp
  bind_direct.cpp
  bind_critical.cpp
  bind_robot_model.cpp
  bind_path.cpp)
# Robot.plan plans through the model pass on the C++ Pinocchio model: no extension without it.
if(NOT TARGET modalbrake_pinocchio)
  message(FATAL_ERROR "The Python extension needs modalbrake::pinocchio: Pinocchio's CMake config "
                      "(pip install libpinocchio) was not found")
endif()
target_link_libraries(_core PRIVATE modalbrake modalbrake_pinocchio)
# Installed in site-packages/modalbrake, next to site-packages/cmeel.prefix/lib, where
# libpinocchio and its dependencies live; outside a wheel also where they were found.
set(_rpath "$ORIGIN/../cmeel.prefix/lib")
if(NOT SKBUILD)
  list(APPEND _rpath "${MODALBRAKE_PINOCCHIO_LIBDIR}")
endif()
set_target_properties(_core PROPERTIES INSTALL_RPATH "${_rpath}")
target_compile_definitions(_core PRIVATE MODALBRAKE_VERSION_INFO="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION modalbrake)

# Type stubs of the compiled module, generated from it after each build and installed
# next to it, so that type checkers and IDEs see its signatures (py.typed ships with the package).
nanobind_add_stub(_core_stub
  MODULE _core
  OUTPUT _core.pyi
  PYTHON_PATH $<TARGET_FILE_DIR:_core>
  DEPENDS _core)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_core.pyi" DESTINATION modalbrake)
