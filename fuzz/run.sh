#!/usr/bin/env bash
# fuzz/run.sh SECONDS [HARNESS...]: builds the libFuzzer harnesses with clang-14, AddressSanitizer
# and UndefinedBehaviorSanitizer (in build-fuzz/, or $RELUME_FUZZ_BUILD), runs each for SECONDS
# ($RELUME_FUZZ_JOBS at a time, default: the core count), and prints per harness the executions,
# the coverage (edges and features) and the crashes. A crash's input is left in
# build-fuzz/fuzz-work/<harness>/artifacts/; once fixed, copy it to fuzz/regressions/<harness>/,
# where ctest replays it. Exits 1 when any harness crashed.
set -euo pipefail
seconds=${1:?usage: fuzz/run.sh SECONDS [HARNESS...]}
shift
root=$(cd "$(dirname "$0")/.." && pwd)
build=${RELUME_FUZZ_BUILD:-$root/build-fuzz}
jobs=${RELUME_FUZZ_JOBS:-$(nproc)}
all=(calibration dataset image launch mesh models ros_image sim_scene virtual_scene)
harnesses=("$@")
if [ $# -eq 0 ]; then harnesses=("${all[@]}"); fi
command -v clang++-14 >/dev/null || { echo "fuzz/run.sh: needs clang-14 (apt-get install clang-14 libclang-rt-14-dev)" >&2; exit 2; }

mkdir -p "$build"
CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DRELUME_FUZZ=ON -DRELUME_SANITIZE=address,undefined -DRELUME_BUILD_TESTS=OFF >"$build/cmake.log" 2>&1 ||
  { cat "$build/cmake.log"; exit 2; }
targets=()
for h in "${harnesses[@]}"; do targets+=("relume_fuzz_$h"); done
cmake --build "$build" -j"$jobs" --target "${targets[@]}" >"$build/build.log" 2>&1 ||
  { tail -50 "$build/build.log"; exit 2; }

dict_for() {
  case $1 in
    launch|sim_scene|virtual_scene|calibration) echo "-dict=$root/fuzz/dict/yaml.dict" ;;
    mesh) echo "-dict=$root/fuzz/dict/ply.dict" ;;
  esac
}
run_one() {
  local h=$1 work=$build/fuzz-work/$1
  rm -rf "$work/artifacts" "$work/tmp"
  mkdir -p "$work/corpus" "$work/artifacts" "$work/tmp"
  # The corpus grows between runs; the seeds are read alongside it every time.
  TMPDIR=$work/tmp ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 \
    LSAN_OPTIONS=suppressions=$root/fuzz/lsan.supp UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$build/fuzz/relume_fuzz_$h" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -print_final_stats=1 -artifact_prefix="$work/artifacts/" $(dict_for "$h") \
    "$work/corpus" "$root/fuzz/corpus/$h" >"$work/log.txt" 2>&1 || true
}
export -f run_one dict_for
export build root seconds
printf '%s\n' "${harnesses[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one {}'

status=0
printf '%-14s %12s %8s %9s %8s\n' harness executions edges features crashes
for h in "${harnesses[@]}"; do
  work=$build/fuzz-work/$h
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log.txt" | tail -1)
  last=$(grep -E '^#[0-9]+' "$work/log.txt" | grep -E 'cov: ' | tail -1 || true)
  cov=$(sed -n 's/.*cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.*ft: \([0-9]*\).*/\1/p' <<<"$last")
  crashes=$(find "$work/artifacts" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) | wc -l)
  printf '%-14s %12s %8s %9s %8s\n' "$h" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$crashes"
  if [ "$crashes" -gt 0 ] || [ -z "$execs" ]; then
    status=1
    { grep -E "ERROR|SUMMARY|fuzz: |runtime error" "$work/log.txt" || true; } | head -5 | sed "s/^/  $h: /"
  fi
done
exit $status
