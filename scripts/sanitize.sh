#!/usr/bin/env bash
# scripts/sanitize.sh [asan|tsan|all]: the test suite under sanitizers, each in a build of its own.
#   asan: every test, built with AddressSanitizer and UndefinedBehaviorSanitizer (build-asan/);
#         a leak, an out-of-bounds access or any undefined behaviour fails the test.
#   tsan: the graph runtime's tests (queues, queue policies, launch files, and the executor with
#         its lockstep and realtime graphs) under ThreadSanitizer (build-tsan/).
# Too slow for .ci/run's budget on two cores (the ASan build alone takes about 25 minutes), so
# it is run by hand before a change to the runtime or a parser lands. Exits non-zero on any
# failure. Extra ctest arguments go in $CTEST_ARGS (for example "-R Learner").
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
what=${1:-all}
jobs=${JOBS:-2}
run_asan() {
  cmake -S "$root" -B "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DRELUME_SANITIZE=address,undefined -DRELUME_TEST_TIMEOUT=1200
  cmake --build "$root/build-asan" -j"$jobs"
  # intercept_strndup=0: Debian's libxkbcommon-x11 reads past a buffer in strndup when Qt opens
  # the viewer's window (HighGUI), which is not ours to fix and would stop the viewer's test.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:intercept_strndup=0 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 LSAN_OPTIONS=suppressions=$root/fuzz/lsan.supp \
    ctest --test-dir "$root/build-asan" -j"$jobs" --output-on-failure ${CTEST_ARGS:-}
}
run_tsan() {
  cmake -S "$root" -B "$root/build-tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DRELUME_SANITIZE=thread -DRELUME_TEST_TIMEOUT=1200
  cmake --build "$root/build-tsan" -j"$jobs" --target graph_tests
  # TBB is not instrumented: its pools' hand-offs would read as races, so only the runtime's own
  # threads (queues, executor, realtime graphs) are checked here.
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
    ctest --test-dir "$root/build-tsan" -j"$jobs" --output-on-failure -R '^(MessageQueue|QueuePolicy|LaunchFile|ExecutorTest)\.' \
    ${CTEST_ARGS:-}
}
case $what in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan && run_tsan ;;
  *) echo "usage: scripts/sanitize.sh [asan|tsan|all]" >&2; exit 2 ;;
esac
