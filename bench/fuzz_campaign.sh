#!/usr/bin/env bash
# The hostile-input fuzz campaign: every reader (OFF, OBJ, PLY, STL, GLB, glTF meshes, _labels.txt
# and .seg label files, collection.json, kit.json) fuzzed on its own for a million executions under
# AddressSanitizer + UndefinedBehaviorSanitizer, from a seed corpus made at run time.
#
# Usage: bench/fuzz_campaign.sh [--dir DIR] [--out FILE] [--runs N] [--readers "off ply ..."] [--no-build]
#   --dir DIR      work folder: the fuzz binary, seeds/, corpus/<reader>/, artifacts/<reader>/,
#                  logs/<reader>.log (default /tmp/icomp-fuzz)
#   --out FILE     write the JSON there (default: stdout); progress goes to stderr
#   --runs N       executions per reader (default 1000000; libFuzzer's -runs, seeds included)
#   --readers "…"  a subset of: off obj ply stl glb gltf labels_txt seg manifest kit_json
#   --no-build     reuse DIR/fuzz_readers
# Environment: CXX (default clang++), MAX_LEN (default 65536 bytes per input), TIMEOUT (seconds per
# input, default 10), RSS_LIMIT_MB (default 2048; a single allocation above it is a finding too),
# SEED (libFuzzer -seed, default 1).
#
# Builds tests/fuzz/fuzz_readers.cpp with clang++ -fsanitize=fuzzer,address,undefined
# -fno-sanitize-recover=undefined (UB stops the run: a finding), -fno-exceptions and the JSON /
# TinyGLTF no-exception modes (a throw would abort: a finding), libstdc++ assertions and Eigen's
# assertions on; one compile, ~2 min. The seed corpus is the binary's own -write_seeds (files made
# by the project's writers and by hand, each checked to read back). Readers run one after another.
#
# Output: {"commit": …, "runs": N, "readers": [{"reader", "executions", "seconds", "exec_per_s",
# "findings", "artifacts", "seeds", "corpus_files", "corpus_bytes", "max_len", "exit_code"}, …]}.
# A finding is a crash-/leak-/timeout-/oom- file libFuzzer wrote (or a run that ended in error
# without one); reproduce one with DIR/fuzz_readers -reader=READER ARTIFACT. Exit status 1 when any
# reader has a finding, 2 on a usage or build error.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dir=/tmp/icomp-fuzz
out=""
runs=1000000
readers="off obj ply stl glb gltf labels_txt seg manifest kit_json"
build=1
while (($#)); do
  case "$1" in
    --dir) dir="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --readers) readers="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "fuzz_campaign: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
cxx="${CXX:-clang++}"
max_len="${MAX_LEN:-65536}"
timeout="${TIMEOUT:-10}"
rss="${RSS_LIMIT_MB:-2048}"
seed="${SEED:-1}"
mkdir -p "$dir"
bin="$dir/fuzz_readers"

if ((build)); then
  echo "fuzz_campaign: building $bin" >&2
  "$cxx" -std=c++17 -O2 -g -fno-omit-frame-pointer \
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -fno-exceptions -DJSON_NOEXCEPTION -DTINYGLTF_NOEXCEPTION -D_GLIBCXX_ASSERTIONS \
    -DEIGEN_DONT_VECTORIZE -DEIGEN_MAX_ALIGN_BYTES=16 -DEIGEN_MAX_STATIC_ALIGN_BYTES=16 \
    -Wall -Wextra -Wno-unused-parameter \
    -I "$root/include" -I /usr/include/eigen3 -I /usr/include/stb \
    "$root/tests/fuzz/fuzz_readers.cpp" -o "$bin" || { echo "fuzz_campaign: build failed" >&2; exit 2; }
fi
[ -x "$bin" ] || { echo "fuzz_campaign: no $bin (drop --no-build)" >&2; exit 2; }

"$bin" -write_seeds="$dir/seeds" >&2 || { echo "fuzz_campaign: the seed corpus could not be made" >&2; exit 2; }

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
commit="$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)"
dirty=""; git -C "$root" diff --quiet HEAD -- include tests/fuzz 2>/dev/null || dirty="+changes"
objects=()
any_finding=0
for reader in $readers; do
  [ -d "$dir/seeds/$reader" ] || { echo "fuzz_campaign: unknown reader '$reader'" >&2; exit 2; }
  corpus="$dir/corpus/$reader" artifacts="$dir/artifacts/$reader/" log="$dir/logs/$reader.log"
  rm -rf "$corpus" "$artifacts"
  mkdir -p "$corpus" "$artifacts" "$dir/logs"
  cp "$dir/seeds/$reader"/* "$corpus/"
  seeds=$(find "$corpus" -type f | wc -l)
  echo "fuzz_campaign: $reader: $runs runs from $seeds seeds (log $log)" >&2
  start=$(date +%s.%N)
  set +e
  "$bin" -reader="$reader" -runs="$runs" -seed="$seed" -max_len="$max_len" -rss_limit_mb="$rss" \
    -timeout="$timeout" -print_final_stats=1 -artifact_prefix="$artifacts" "$corpus" >"$log" 2>&1
  code=$?
  set -e
  end=$(date +%s.%N)
  seconds=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
  executions=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | tail -1 | grep -oE '[0-9]+$' || true)
  [ -n "$executions" ] || executions=$(grep -oE '^Done [0-9]+ runs' "$log" | tail -1 | grep -oE '[0-9]+' || echo 0)
  found=()
  while IFS= read -r f; do found+=("$f"); done < <(find "$artifacts" -type f \( -name 'crash-*' -o -name 'leak-*' \
    -o -name 'timeout-*' -o -name 'oom-*' \) | sort)
  findings=${#found[@]}
  ((code != 0 && findings == 0)) && findings=1  # ended in error without an artifact: still a finding
  ((findings)) && any_finding=1
  list=""
  for f in "${found[@]}"; do list+="${list:+, }\"$f\""; done
  corpus_files=$(find "$corpus" -type f | wc -l)
  corpus_bytes=$(du -sb "$corpus" | cut -f1)
  rate=$(awk -v n="$executions" -v s="$seconds" 'BEGIN { printf "%.0f", (s > 0 ? n / s : 0) }')
  objects+=("{\"reader\": \"$reader\", \"executions\": $executions, \"seconds\": $seconds, \"exec_per_s\": $rate, \"findings\": $findings, \"artifacts\": [$list], \"seeds\": $seeds, \"corpus_files\": $corpus_files, \"corpus_bytes\": $corpus_bytes, \"max_len\": $max_len, \"exit_code\": $code}")
  echo "fuzz_campaign: $reader: $executions executions in $seconds s, $findings findings" >&2
  if ((findings)); then grep -m3 -E 'ERROR|runtime error|fuzz_readers \[' "$log" >&2 || true; fi
done

json="{\"commit\": \"$commit$dirty\", \"runs\": $runs, \"max_len\": $max_len, \"timeout_s\": $timeout, \"rss_limit_mb\": $rss, \"readers\": ["
for ((i = 0; i < ${#objects[@]}; ++i)); do json+=$'\n  '"${objects[$i]}"; ((i + 1 < ${#objects[@]})) && json+=","; done
json+=$'\n]}'
if [ -n "$out" ]; then printf '%s\n' "$json" >"$out"; echo "fuzz_campaign: wrote $out" >&2; else printf '%s\n' "$json"; fi
exit "$any_finding"
