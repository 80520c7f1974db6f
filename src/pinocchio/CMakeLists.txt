# modalbrake::pinocchio: the core's robot model on Pinocchio (the C++ library the `pin`
# wheel ships through libpinocchio). One translation unit compiles Pinocchio.
add_library(modalbrake_pinocchio STATIC pinocchio_model.cpp)
add_library(modalbrake::pinocchio ALIAS modalbrake_pinocchio)
target_link_libraries(modalbrake_pinocchio
  PUBLIC modalbrake
  PRIVATE pinocchio::pinocchio_default pinocchio::pinocchio_parsers)
target_compile_options(modalbrake_pinocchio PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
# The directory of libpinocchio, for the RPATH of whatever links this target.
get_target_property(_pinocchio_location pinocchio::pinocchio_default IMPORTED_LOCATION_RELEASE)
if(NOT _pinocchio_location)
  get_target_property(_pinocchio_location pinocchio::pinocchio_default LOCATION)
endif()
get_filename_component(MODALBRAKE_PINOCCHIO_LIBDIR "${_pinocchio_location}" DIRECTORY)
set(MODALBRAKE_PINOCCHIO_LIBDIR "${MODALBRAKE_PINOCCHIO_LIBDIR}" PARENT_SCOPE)

# The Panda of example-robot-data (a dependency of the `pin` wheel's users), for the tests
# and the control-loop example.
find_file(MODALBRAKE_PANDA_URDF panda.urdf
          PATHS ${CMAKE_PREFIX_PATH} PATH_SUFFIXES share/example-robot-data/robots/panda_description/urdf
          NO_DEFAULT_PATH)
