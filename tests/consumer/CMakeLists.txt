# A downstream project: an installed icomp is found by find_package and runs the whole pipeline.
# Its own code uses Eigen as Eigen's defaults have it (a second translation unit that never sees
# icomp), and icomp::icomp must not change that: the two units then agree on Eigen's types.
cmake_minimum_required(VERSION 3.20)
project(icomp_consumer LANGUAGES CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)  # the pipeline unoptimized takes minutes
endif()
find_package(icomp REQUIRED)
add_executable(consumer main.cpp own_eigen_code.cpp)
target_link_libraries(consumer PRIVATE icomp::icomp)
enable_testing()
add_test(NAME consumer COMMAND consumer)
set_tests_properties(consumer PROPERTIES TIMEOUT 300)
