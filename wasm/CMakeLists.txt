# icomp.mjs + icomp.wasm: the embind bindings as one ES module for the page, its worker and node.
add_executable(icomp_wasm icomp_bindings.cpp)
set_target_properties(icomp_wasm PROPERTIES OUTPUT_NAME icomp SUFFIX ".mjs")
target_link_libraries(icomp_wasm PRIVATE icomp::icomp icomp_build_flags)
target_link_options(icomp_wasm PRIVATE --bind -sMODULARIZE=1 -sEXPORT_ES6=1 -sEXPORT_NAME=createIcomp
  -sENVIRONMENT=web,worker,node -sALLOW_MEMORY_GROWTH=1 -sMAXIMUM_MEMORY=4GB
  "--pre-js=${CMAKE_CURRENT_SOURCE_DIR}/node_esm_pre.js")
set_property(TARGET icomp_wasm APPEND PROPERTY LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/node_esm_pre.js")
if(ICOMP_BUILD_TESTS)
  add_test(NAME wasm.module COMMAND node "${PROJECT_SOURCE_DIR}/tests/node/wasm_module_test.mjs"
    "$<TARGET_FILE:icomp_wasm>")
  # The bindings' kit against the native CLI's (scripts/test.sh builds the native configuration first).
  set(ICOMP_NATIVE_CLI "${PROJECT_SOURCE_DIR}/build/native/native_cli/icomp" CACHE FILEPATH "native icomp for wasm.matches_cli")
  if(EXISTS "${ICOMP_NATIVE_CLI}")
    add_test(NAME wasm.matches_cli COMMAND node "${PROJECT_SOURCE_DIR}/tests/node/kit_matches_cli.mjs"
      "$<TARGET_FILE:icomp_wasm>" "${ICOMP_NATIVE_CLI}" "${CMAKE_BINARY_DIR}/test-output/matches_cli")
    set_tests_properties(wasm.matches_cli PROPERTIES TIMEOUT 600)
  else()
    message(STATUS "wasm.matches_cli not registered: no native icomp at ${ICOMP_NATIVE_CLI} (build the native configuration first)")
  endif()
endif()
