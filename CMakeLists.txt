cmake_minimum_required(VERSION 3.18)
# The version below is the only place it is written: scikit-build-core reads it for
# the Python package metadata, and version.hpp is generated from it.
project(modalbrake VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(MODALBRAKE_BUILD_TESTS "Build the C++ tests (GoogleTest)" OFF)
option(MODALBRAKE_BUILD_BENCHMARKS "Build the C++ benchmarks" OFF)
option(MODALBRAKE_BUILD_EXAMPLES "Build the C++ examples" OFF)
option(MODALBRAKE_BUILD_PYTHON "Build the nanobind extension" OFF)

# Eigen from a package: Debian's libeigen3-dev, or PyPI's cmeel-eigen (a build
# requirement in pyproject.toml, found through the Python prefix).
if(NOT TARGET Eigen3::Eigen)
  find_package(Python COMPONENTS Interpreter QUIET)
  if(Python_FOUND)
    execute_process(
      COMMAND "${Python_EXECUTABLE}" -c "import cmeel, sys; sys.stdout.write(cmeel.__path__[0] + '/../cmeel.prefix')"
      OUTPUT_VARIABLE _cmeel_prefix ERROR_QUIET)
    if(_cmeel_prefix)
      list(APPEND CMAKE_PREFIX_PATH "${_cmeel_prefix}")
    endif()
  endif()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
endif()

configure_file(include/modalbrake/version.hpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/include/modalbrake/version.hpp @ONLY)

add_library(modalbrake STATIC
  src/result.cpp
  src/instantiations.cpp)
add_library(modalbrake::modalbrake ALIAS modalbrake)
target_include_directories(modalbrake PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(modalbrake PUBLIC Eigen3::Eigen)
target_compile_options(modalbrake PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

# The robot model on Pinocchio (src/pinocchio), where its CMake config is found. That
# config requires urdfdom_headers (PyPI: cmeel-urdfdom-headers), or fails the configure.
find_package(urdfdom_headers CONFIG QUIET)
if(urdfdom_headers_FOUND)
  find_package(pinocchio CONFIG QUIET)
endif()
option(MODALBRAKE_BUILD_PINOCCHIO "Build modalbrake::pinocchio, the robot model on Pinocchio" ${pinocchio_FOUND})
if(MODALBRAKE_BUILD_PINOCCHIO)
  add_subdirectory(src/pinocchio)
endif()

if(MODALBRAKE_BUILD_PYTHON)
  add_subdirectory(python/bindings)
endif()
if(MODALBRAKE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
if(MODALBRAKE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(MODALBRAKE_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(NOT SKBUILD)
  # `cmake --install` gives a package that `find_package(modalbrake CONFIG)` finds:
  # the target modalbrake::modalbrake, its headers, and a config that finds Eigen again.
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  set(MODALBRAKE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/modalbrake)
  install(TARGETS modalbrake EXPORT modalbrakeTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY include/modalbrake DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/modalbrake/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/modalbrake)
  install(EXPORT modalbrakeTargets NAMESPACE modalbrake:: DESTINATION ${MODALBRAKE_CMAKE_DIR})
  if(TARGET modalbrake_pinocchio)
    set_target_properties(modalbrake_pinocchio PROPERTIES EXPORT_NAME pinocchio)
    install(TARGETS modalbrake_pinocchio EXPORT modalbrakePinocchioTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
    install(EXPORT modalbrakePinocchioTargets NAMESPACE modalbrake:: DESTINATION ${MODALBRAKE_CMAKE_DIR})
  endif()
  configure_package_config_file(cmake/modalbrakeConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/modalbrakeConfig.cmake INSTALL_DESTINATION ${MODALBRAKE_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/modalbrakeConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/modalbrakeConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/modalbrakeConfigVersion.cmake
          DESTINATION ${MODALBRAKE_CMAKE_DIR})
  install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/modalbrake)
  install(FILES package.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/modalbrake)
endif()
