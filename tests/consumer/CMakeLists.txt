# A downstream project: proves that an installed icomp is found by find_package and usable.
cmake_minimum_required(VERSION 3.20)
project(icomp_consumer LANGUAGES CXX)
find_package(icomp REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE icomp::icomp)
enable_testing()
add_test(NAME consumer COMMAND consumer)
