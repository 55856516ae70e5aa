#!/usr/bin/env bash
# Sets up the machine and runs every test icomp has:
#   native   Release build, all doctest suites, CLI tests, browser tests (ctest)
#   check    clang + AddressSanitizer + UndefinedBehaviorSanitizer + -fno-exceptions: the same suites
#            but those on ../shared/data, the fuzz targets' short runs, and the icomp command on the
#            catalogue of bad input (its other tests run natively)
#   wasm     the same suites built with em++ and run under node (ctest's emulator)
#   consumer `cmake --install`, then a downstream project does find_package(icomp)
# Usage: scripts/test.sh [native|check|wasm|consumer ...]   (default: all)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
jobs="${ICOMP_JOBS:-$(nproc)}"
configs=("$@"); ((${#configs[@]})) || configs=(native check wasm consumer)
launcher=(); command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# Cache hits across clones in other folders (CI builds a fresh clone): paths relative to the root.
export CCACHE_BASEDIR="$root" CCACHE_NOHASHDIR=1
summary=()
passed=0; failed=0; skipped=0

run_ctest() {  # name builddir [ctest arguments]
  local log="$2/ctest.log"
  if ctest --test-dir "$2" --output-on-failure -j "$jobs" "${@:3}" 2>&1 | tee "$log"; then :; fi
  local p f s
  # Skipped tests (the `data` ones where ../shared/data is absent) count in ctest's total.
  s=$(grep -c '(Skipped)$' "$log" || true)
  p=$(grep -oE '[0-9]+ tests failed out of [0-9]+' "$log" | tail -1 | awk -v s="$s" '{print $6 - $1 - s}')
  f=$(grep -oE '[0-9]+ tests failed out of [0-9]+' "$log" | tail -1 | awk '{print $1}')
  [ -n "$p" ] || { p=0; f=1; }
  passed=$((passed + p)); failed=$((failed + f)); skipped=$((skipped + s))
  summary+=("$1: $p passed, $f failed, $s skipped ($(( (SECONDS - config_start) / 60 )) min $(( (SECONDS - config_start) % 60 )) s with its build)")
}

for config in "${configs[@]}"; do
  echo "=== $config ===" >&2
  config_start=$SECONDS
  case "$config" in
    native)
      cmake -S "$root" -B "$root/build/native" -DCMAKE_BUILD_TYPE=Release -DICOMP_BUILD_BENCH=OFF "${launcher[@]}" >/dev/null
      cmake --build "$root/build/native" -j "$jobs"
      run_ctest native "$root/build/native" ;;
    check)
      # Line tables, not full debug info: sanitizer reports keep file:line, and compiling is faster
      # (the pipeline suite, measured alone: 169 s instead of 231 s). No NDEBUG: Eigen's index and size checks and the
      # core's own assertions run here too (the suites' time 137 -> 155 s).
      CXX=clang++ cmake -S "$root" -B "$root/build/check" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only" \
        -DICOMP_SANITIZE=address,undefined -DICOMP_NO_EXCEPTIONS=ON \
        -DICOMP_BUILD_BENCH=OFF "${launcher[@]}" >/dev/null
      cmake --build "$root/build/check" -j "$jobs"
      # The suites on generated data only: the `data` ones (third-party meshes, minutes under the
      # sanitizers) run natively and under wasm.
      ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 run_ctest check "$root/build/check" -LE data ;;
    wasm)
      emcmake cmake -S "$root" -B "$root/build/wasm" -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_CROSSCOMPILING_EMULATOR=/usr/bin/node -DICOMP_BUILD_BENCH=OFF -DICOMP_BUILD_CLI=OFF "${launcher[@]}" >/dev/null
      cmake --build "$root/build/wasm" -j "$jobs"
      run_ctest wasm "$root/build/wasm" ;;
    consumer)
      cmake -S "$root" -B "$root/build/install-src" -DICOMP_BUILD_TESTS=OFF -DICOMP_BUILD_CLI=OFF \
        -DICOMP_BUILD_BENCH=OFF >/dev/null
      cmake --install "$root/build/install-src" --prefix "$root/build/install" >/dev/null
      cmake -S "$root/tests/consumer" -B "$root/build/consumer" -DCMAKE_PREFIX_PATH="$root/build/install" >/dev/null
      cmake --build "$root/build/consumer" -j "$jobs"
      run_ctest consumer "$root/build/consumer" ;;
    *) echo "unknown configuration '$config' (native, check, wasm, consumer)" >&2; exit 2 ;;
  esac
done
printf '%s\n' "${summary[@]}"
echo "total: $passed passed, $failed failed, $skipped skipped"
[ "$failed" = 0 ]
