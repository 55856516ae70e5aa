# The doctest suites, tests/test_<area>.cpp (a stage folder each), make one executable, icomp_tests,
# compiled as the three translation units suites_*.cpp include them in, plus one main and one
# compiled tinygltf. The core is header-only: each translation unit compiles every core function it
# uses, so with a translation unit per suite the suites from the common loops on compiled most of the
# pipeline five times over. A cold native build (GCC, the suites and the CLI): 11.2 min of compile
# time, 6.1 min on 2 cores, a unit per file; 6.5 and 4.3 with these units and the CLI's as one.
# ctest runs each suite as its own test (doctest's --source-file filter), natively directly and
# with Emscripten through node (CMAKE_CROSSCOMPILING_EMULATOR).
add_library(icomp_test_main OBJECT main.cpp gltf_implementation.cpp)
target_link_libraries(icomp_test_main PUBLIC icomp::icomp doctest::doctest icomp_build_flags)
get_filename_component(ICOMP_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(ICOMP_TEST_OUTPUT_DIR "${CMAKE_BINARY_DIR}/test-output")
target_compile_definitions(icomp_test_main PRIVATE DOCTEST_CONFIG_COLORS_NONE
  ICOMP_SHARED_DATA_DIR="${ICOMP_SHARED_DATA_DIR}" ICOMP_TEST_OUTPUT_DIR="${ICOMP_TEST_OUTPUT_DIR}" ICOMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
file(MAKE_DIRECTORY "${ICOMP_TEST_OUTPUT_DIR}")

# The heaviest translation unit first, so a parallel build does not end on it alone.
set(ICOMP_TEST_UNITS suites_loops_to_kit.cpp suites_collection_to_contours.cpp suites_foundation.cpp)
set(_included "")
foreach(unit IN LISTS ICOMP_TEST_UNITS)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${unit}")
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/${unit}" _lines REGEX "^#include \"test_[a-z_]+\\.cpp\"")
  foreach(line IN LISTS _lines)
    string(REGEX REPLACE "^#include \"test_([a-z_]+)\\.cpp\".*" "\\1" area "${line}")
    list(APPEND _included ${area})
  endforeach()
endforeach()
file(GLOB ICOMP_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
foreach(src IN LISTS ICOMP_TEST_SOURCES)
  get_filename_component(area "${src}" NAME_WE)
  string(REGEX REPLACE "^test_" "" area "${area}")
  if(NOT area IN_LIST _included)
    message(FATAL_ERROR "tests/test_${area}.cpp is in none of ${ICOMP_TEST_UNITS}: include it in one")
  endif()
endforeach()

add_executable(icomp_tests ${ICOMP_TEST_UNITS} $<TARGET_OBJECTS:icomp_test_main>)
target_link_libraries(icomp_tests PRIVATE icomp::icomp doctest::doctest icomp_build_flags)
target_compile_definitions(icomp_tests PRIVATE
  ICOMP_SHARED_DATA_DIR="${ICOMP_SHARED_DATA_DIR}"
  ICOMP_TEST_OUTPUT_DIR="${ICOMP_TEST_OUTPUT_DIR}"
  ICOMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DOCTEST_CONFIG_COLORS_NONE)
if(EMSCRIPTEN)
  # .cjs: the repository's package.json says "type": "module", under which node would refuse
  # emscripten's CommonJS loader (__dirname is not defined).
  set_target_properties(icomp_tests PROPERTIES SUFFIX ".cjs")
  # -O1 at link (after the build type's -O3, so it wins) skips binaryen's whole-module passes:
  # the pipeline suite linked in 1.5 s instead of 16 s and ran as fast (10.9 s either way);
  # the code is already optimized per object at -O3.
  target_link_options(icomp_tests PRIVATE -sALLOW_MEMORY_GROWTH=1 -sENVIRONMENT=node
    -sWASM_ASYNC_COMPILATION=0 -sNODERAWFS=1 -sEXIT_RUNTIME=1 -sTOTAL_STACK=8MB -O1)
endif()
# Relative run times (measured): ctest -j starts the costliest first.
set(ICOMP_TEST_COST_pipeline 100)
set(ICOMP_TEST_COST_collection 50)
set(ICOMP_TEST_COST_contour 25)
set(ICOMP_TEST_COST_deform 25)
# The cases that read ../shared/data (doctest suite "data") run as <area>.data, labelled `data`,
# and are reported as skipped where the folder is absent (a fresh clone): `ctest -LE data` leaves them out.
# Cases in the doctest suite "heavy" (each builds one more kit) are left out of the sanitizer
# build: natively they are 14.6 of the pipeline suite's 28 s, and it took 10.5 minutes under ASan + UBSan. They run natively and
# under wasm.
set(_exclude "data")
if(ICOMP_SANITIZE)
  set(_exclude "data,heavy")
endif()
foreach(area IN LISTS _included)
  add_test(NAME ${area} COMMAND icomp_tests "--source-file=*test_${area}.cpp" "--test-suite-exclude=${_exclude}")
  set_tests_properties(${area} PROPERTIES TIMEOUT 900)
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/test_${area}.cpp" _data_cases REGEX "doctest::test_suite\\(\"data\"\\)")
  if(_data_cases)
    add_test(NAME ${area}.data COMMAND icomp_tests "--source-file=*test_${area}.cpp" "--test-suite=data")
    set_tests_properties(${area}.data PROPERTIES TIMEOUT 900 LABELS data SKIP_RETURN_CODE 77)
  endif()
  if(DEFINED ICOMP_TEST_COST_${area})
    set_tests_properties(${area} PROPERTIES COST ${ICOMP_TEST_COST_${area}})
  endif()
endforeach()

# JavaScript side: the page's library checks (node), and browser tests of the configurator page in
# Debian's headless Chromium against the wasm module this build makes. Each browser test starts a
# Chromium, so they run serially; `ctest -R '^browser\.'` runs them alone.
find_program(ICOMP_NODE node)
if(ICOMP_NODE AND TEST components AND EXISTS "${PROJECT_SOURCE_DIR}/node_modules/manifold-3d"
   AND EXISTS "${PROJECT_SOURCE_DIR}/node_modules/gltf-validator")
  # manifold-3d and gltf-validator judge the files the components suite exported.
  add_test(NAME components.node COMMAND ${ICOMP_NODE} "${PROJECT_SOURCE_DIR}/tests/node/check_components.mjs"
           --genus 0 "${ICOMP_TEST_OUTPUT_DIR}/components")
  set_tests_properties(components PROPERTIES FIXTURES_SETUP components_files)
  set_tests_properties(components.node PROPERTIES FIXTURES_REQUIRED components_files TIMEOUT 300)
endif()
if(ICOMP_NODE AND EXISTS "${PROJECT_SOURCE_DIR}/node_modules/playwright-core")
  add_test(NAME browser.lib COMMAND ${ICOMP_NODE} "${PROJECT_SOURCE_DIR}/tests/browser/lib_test.mjs")
  if(EMSCRIPTEN AND ICOMP_BUILD_WASM AND EXISTS /usr/bin/chromium)
    foreach(t open_kit seam_gap bad_kit layout bad_upload build_example paint cancel pick_url)
      add_test(NAME browser.${t} COMMAND ${ICOMP_NODE} "${PROJECT_SOURCE_DIR}/tests/browser/browser_test.mjs"
        --test ${t} --out "${ICOMP_TEST_OUTPUT_DIR}/browser/${t}" --wasm-dir "${CMAKE_BINARY_DIR}/wasm")
      set_tests_properties(browser.${t} PROPERTIES TIMEOUT 1800 RUN_SERIAL ON)
    endforeach()
    # the page's stability, interference marks, filtered Random and print plates against the native
    # CLI on a kit it builds (ICOMP_NATIVE_CLI, wasm/CMakeLists.txt); 77 = skipped without it
    add_test(NAME browser.chimera_checks COMMAND ${ICOMP_NODE} "${PROJECT_SOURCE_DIR}/tests/browser/browser_test.mjs"
      --test chimera_checks --out "${ICOMP_TEST_OUTPUT_DIR}/browser/chimera_checks" --wasm-dir "${CMAKE_BINARY_DIR}/wasm"
      --cli "${ICOMP_NATIVE_CLI}")
    set_tests_properties(browser.chimera_checks PROPERTIES TIMEOUT 1800 RUN_SERIAL ON SKIP_RETURN_CODE 77)
  endif()
endif()
# The page's placements (web/lib/kit.js planAssembly) against `icomp assemble --json`'s (issue #37):
# on kits built from the generated creatures and chairs, and the creatures' kit cut into groups of
# slots; and on the FourLeg kit of ../shared/data that cli.fourleg builds (its work folder's
# fourleg/; built here when absent), which exits 77 where ../shared/data is absent.
if(ICOMP_NODE AND TARGET icomp_cli AND NOT EMSCRIPTEN AND NOT ICOMP_SANITIZE)
  add_test(NAME node.placements_match_cli COMMAND ${ICOMP_NODE} "${PROJECT_SOURCE_DIR}/tests/node/placements_match_cli.mjs"
    $<TARGET_FILE:icomp_cli> "${ICOMP_TEST_OUTPUT_DIR}/placements_match_cli")
  add_test(NAME node.placements_match_cli_fourleg COMMAND ${ICOMP_NODE} "${PROJECT_SOURCE_DIR}/tests/node/placements_match_cli.mjs"
    $<TARGET_FILE:icomp_cli> "${ICOMP_TEST_OUTPUT_DIR}/placements_match_cli_fourleg"
    --kit "${ICOMP_TEST_OUTPUT_DIR}/cli/fourleg/fourleg" --data "${ICOMP_SHARED_DATA_DIR}/lpsb/FourLeg")
  set_tests_properties(node.placements_match_cli node.placements_match_cli_fourleg PROPERTIES TIMEOUT 900)
  set_tests_properties(node.placements_match_cli_fourleg PROPERTIES LABELS data SKIP_RETURN_CODE 77 DEPENDS cli.fourleg)
endif()

# libFuzzer target over every reader (clang only). In the sanitizer build ctest runs a short,
# seeded campaign per reader, fuzz.<reader> (-reader=<reader>, 30000 runs each from the seed corpus
# fuzz.seeds writes; 27 s in all, serially); bench/fuzz_campaign.sh runs each for 1M executions. By hand:
# build/check/tests/fuzz_readers -reader=ply -max_len=65536 DIR (no -reader: every reader on each input).
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang" AND ICOMP_SANITIZE AND NOT EMSCRIPTEN)
  add_executable(fuzz_readers fuzz/fuzz_readers.cpp)
  target_link_libraries(fuzz_readers PRIVATE icomp::icomp icomp_build_flags)
  target_compile_options(fuzz_readers PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_readers PRIVATE -fsanitize=fuzzer)
  # Written afresh each run (libFuzzer adds what it finds to the corpus it is given).
  set(_fuzz_seeds "${ICOMP_TEST_OUTPUT_DIR}/fuzz_seeds")
  add_test(NAME fuzz.seeds COMMAND fuzz_readers "-write_seeds=${_fuzz_seeds}")
  set_tests_properties(fuzz.seeds PROPERTIES FIXTURES_SETUP fuzz_seeds)
  foreach(reader off obj ply stl glb gltf labels_txt seg manifest kit_json)
    add_test(NAME fuzz.${reader} COMMAND fuzz_readers -reader=${reader} -runs=30000 -seed=1 -max_len=4096
             "${_fuzz_seeds}/${reader}")
    set_tests_properties(fuzz.${reader} PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 300)
  endforeach()
endif()

# The icomp command on the built-in example (natively; in the sanitizer build only the catalogue
# of bad input, whose point is that no input crashes it).
set(_cli_work "${ICOMP_TEST_OUTPUT_DIR}/cli")
if(TARGET icomp_cli AND NOT EMSCRIPTEN AND NOT ICOMP_SANITIZE)
  foreach(case example eval usage build deterministic validate assemble plate connectors messy inspect_agrees)
    add_test(NAME cli.${case} COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh" ${case}
      $<TARGET_FILE:icomp_cli> "${_cli_work}" "${PROJECT_SOURCE_DIR}")
    set_tests_properties(cli.${case} PROPERTIES TIMEOUT 900 RESOURCE_LOCK cli_work)
  endforeach()
  # The cases that share nothing with the others (their own example, or ../shared/data): a work folder each, run alongside.
  foreach(case chairs fold_example fourleg eval_fourleg pose_fourleg lpsb subset)
    add_test(NAME cli.${case} COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh" ${case}
      $<TARGET_FILE:icomp_cli> "${_cli_work}/${case}" "${PROJECT_SOURCE_DIR}")
    set_tests_properties(cli.${case} PROPERTIES TIMEOUT 900)
  endforeach()
  # The cases on ../shared/data exit 77 where it is absent: reported as skipped, not passed.
  set_tests_properties(cli.fourleg cli.eval_fourleg cli.pose_fourleg cli.lpsb PROPERTIES LABELS data SKIP_RETURN_CODE 77)
  add_test(NAME docs.reliability_table COMMAND bash -c
    "diff <(bash '${CMAKE_CURRENT_SOURCE_DIR}/cli/hostile_input.sh' --table) <(sed -n '/catalogue: begin/,/catalogue: end/p' '${PROJECT_SOURCE_DIR}/docs/reliability.md' | sed '1d;$d')")
  add_test(NAME docs.option_table COMMAND bash -c
    "diff <('$<TARGET_FILE:icomp_cli>' build --help-options-markdown) <(sed -n '/option table: begin/,/option table: end/p' '${PROJECT_SOURCE_DIR}/docs/cli.md' | sed '1d;$d')")
  set_tests_properties(cli.lpsb PROPERTIES COST 200)
  set_tests_properties(cli.fourleg cli.eval_fourleg cli.pose_fourleg PROPERTIES COST 100)
  # example → build → (deterministic, validate, assemble); usage and eval need the example only.
  set_tests_properties(cli.example PROPERTIES FIXTURES_SETUP cli_example)
  set_tests_properties(cli.eval cli.usage cli.build PROPERTIES FIXTURES_REQUIRED cli_example)
  set_tests_properties(cli.build PROPERTIES FIXTURES_SETUP cli_kit)
  set_tests_properties(cli.deterministic cli.validate cli.assemble cli.plate PROPERTIES FIXTURES_REQUIRED "cli_example;cli_kit")
endif()
if(TARGET icomp_cli AND NOT EMSCRIPTEN)
  # The catalogue of bad input (docs/reliability.md): a sandbox per case, its own example.
  # The catalogue in three shards (every third row each, a work folder each), so ctest -j runs them
  # side by side: as one test it was the suite's longest (222 s of a 338 s native run).
  foreach(shard 0 1 2)
    math(EXPR _n "${shard} + 1")
    add_test(NAME cli.hostile_input.${_n} COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/cli/hostile_input.sh"
      $<TARGET_FILE:icomp_cli> "${_cli_work}/hostile_input_${_n}" "${PROJECT_SOURCE_DIR}" --shard ${shard}/3)
    set_tests_properties(cli.hostile_input.${_n} PROPERTIES TIMEOUT 900 COST 80)
  endforeach()
endif()
