# A C++ project outside this tree, as a user writes it: it finds the installed
# modalbrake with find_package and links modalbrake::modalbrake.
cmake_minimum_required(VERSION 3.18)
project(modalbrake_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)

find_package(modalbrake 0.1 CONFIG REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE modalbrake::modalbrake)

# The Pinocchio robot model comes with the package where it was built.
if(MODALBRAKE_EXPECT_PINOCCHIO AND NOT TARGET modalbrake::pinocchio)
  message(FATAL_ERROR "modalbrake was built with modalbrake::pinocchio, but the installed package lacks it")
endif()
if(TARGET modalbrake::pinocchio)
  add_executable(consumer_pinocchio pinocchio.cpp)
  target_link_libraries(consumer_pinocchio PRIVATE modalbrake::pinocchio)
endif()
