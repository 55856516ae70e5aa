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
endif()
