cmake_minimum_required(VERSION 3.20)
project(icomp VERSION 0.1.0 LANGUAGES CXX)

# Tests, the command, benchmarks and bindings build by default only when icomp is the top-level
# project, not when a consumer adds it with add_subdirectory.
string(COMPARE EQUAL "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_SOURCE_DIR}" ICOMP_TOP_LEVEL)
option(ICOMP_BUILD_TESTS "doctest suites (native, or under node with Emscripten)" ${ICOMP_TOP_LEVEL})
option(ICOMP_BUILD_CLI "the icomp command" ${ICOMP_TOP_LEVEL})
option(ICOMP_BUILD_BENCH "benchmark drivers printing JSON" ${ICOMP_TOP_LEVEL})
option(ICOMP_BUILD_WASM "embind bindings (Emscripten only)" ${ICOMP_TOP_LEVEL})
option(ICOMP_NO_EXCEPTIONS "build everything with -fno-exceptions (checks the core needs none)" OFF)
set(ICOMP_SANITIZE "" CACHE STRING "sanitizers to build with, e.g. address,undefined")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(IcompDeps)

# The header-only core.
add_library(icomp INTERFACE)
add_library(icomp::icomp ALIAS icomp)
target_include_directories(icomp INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(icomp INTERFACE cxx_std_17)
target_link_libraries(icomp INTERFACE Eigen3::Eigen glm::glm nlohmann_json::nlohmann_json tinygltf::headers)
# Flags every project executable shares.
add_library(icomp_build_flags INTERFACE)
if(ICOMP_NO_EXCEPTIONS)
  target_compile_options(icomp_build_flags INTERFACE -fno-exceptions)
  target_compile_definitions(icomp_build_flags INTERFACE
    JSON_NOEXCEPTION TINYGLTF_NOEXCEPTION DOCTEST_CONFIG_NO_EXCEPTIONS_BUT_WITH_ALL_ASSERTS)
elseif(EMSCRIPTEN)
  target_compile_options(icomp_build_flags INTERFACE -fexceptions)
  target_link_options(icomp_build_flags INTERFACE -fexceptions)
endif()
if(EMSCRIPTEN)
  # WebAssembly SIMD (Chrome 91, Firefox 89, Safari 16.4, node 16.4): the Bvh's four-lane box test
  # and LLVM's vectorized loops, IEEE operations lane by lane, so kits still match the native CLI
  # (wasm.matches_cli). Measured in node on the built-in example: cold build 3.0 → 2.7 s, warm
  # 2.35 → 2.0 s.
  target_compile_options(icomp_build_flags INTERFACE -msimd128)
  target_link_options(icomp_build_flags INTERFACE -msimd128)
endif()
# Eigen's SIMD kernels (SSE2 on x86-64) sum dot products, norms and matrix products in another
# order than its scalar code, and WebAssembly gets the scalar code (Eigen 3.4 has no wasm SIMD).
# §4's contour flow amplifies that last-bit difference about 1e8-fold, so with SIMD a native kit
# parted from the browser's by 1e-8 of the print height; without it both builds run the same
# arithmetic (measured: the same §4 contours to the bit). FourLeg's bench_pipeline shows no
# difference beyond the host's noise (back to back: 20.9 / 20.2 s and 19.7 / 19.9 s, without / with
# SIMD). Alignment stays at 16 bytes, the ABI of Eigen types in default builds of other code. These
# are icomp's own targets' settings (the CLI, the module, tests, benchmarks), not its consumers':
# icomp::icomp leaves a consumer's Eigen as the consumer configures it.
option(ICOMP_EIGEN_SIMD "let Eigen use SIMD natively (faster; native kits then differ from the browser's in the last bits)" OFF)
if(NOT ICOMP_EIGEN_SIMD AND NOT EMSCRIPTEN)
  target_compile_definitions(icomp_build_flags INTERFACE EIGEN_DONT_VECTORIZE EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
endif()

if(ICOMP_SANITIZE)
  target_compile_options(icomp_build_flags INTERFACE -fsanitize=${ICOMP_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(icomp_build_flags INTERFACE -fsanitize=${ICOMP_SANITIZE})
endif()
if(NOT MSVC)
  target_compile_options(icomp_build_flags INTERFACE -Wall -Wextra -Wno-unused-parameter)
endif()

if(ICOMP_BUILD_TESTS)
  enable_testing()
endif()
if(ICOMP_BUILD_CLI AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/native_cli/CMakeLists.txt)
  add_subdirectory(native_cli)
endif()
# The bindings before the tests: the module is one of the longest compiles, started first.
if(ICOMP_BUILD_WASM AND EMSCRIPTEN AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/wasm/CMakeLists.txt)
  add_subdirectory(wasm)
endif()
if(ICOMP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(ICOMP_BUILD_BENCH AND NOT EMSCRIPTEN AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

# Install: headers plus an icompConfig.cmake so downstream projects can find_package(icomp).
if(NOT EMSCRIPTEN)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(DIRECTORY include/icomp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
  install(TARGETS icomp EXPORT icompTargets)
  install(EXPORT icompTargets NAMESPACE icomp:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/icomp)
  configure_package_config_file(cmake/icompConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/icompConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/icomp)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/icompConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/icompConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/icompConfigVersion.cmake
    cmake/IcompDeps.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/icomp)
  if(TARGET icomp_cli)
    install(TARGETS icomp_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endif()
