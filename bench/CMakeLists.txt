# Benchmark drivers: one executable per bench/bench_<name>.cpp, each printing one JSON document.
# A driver named bench_<name>_ipopt.cpp compares against IPOPT and is built only when Debian's
# coinor-libipopt-dev is installed (IPOPT is never a dependency of the library).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
endif()
file(GLOB ICOMP_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp")
get_filename_component(ICOMP_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
foreach(src IN LISTS ICOMP_BENCH_SOURCES)
  get_filename_component(name "${src}" NAME_WE)
  if(name MATCHES "_ipopt$" AND NOT IPOPT_FOUND)
    message(STATUS "icomp: ${name} skipped (no coinor-libipopt-dev)")
    continue()
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE icomp::icomp icomp_build_flags)
  target_compile_definitions(${name} PRIVATE ICOMP_SHARED_DATA_DIR="${ICOMP_SHARED_DATA_DIR}")
  # The optimizer's test problems (tests/optim_problems/) are not part of the installed API.
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests")
  if(name MATCHES "_ipopt$")
    target_link_libraries(${name} PRIVATE PkgConfig::IPOPT)
  endif()
endforeach()
