#!/usr/bin/env bash
# bench/long_run.sh [FRAMES] [OUT] [launch args...]: the soak run (launch/long_run.yaml), e.g.
# with memory_budget_mb=4; the learner's peak memory is in OUT/stderr.txt. Samples the relume
# process's resident memory every second into OUT/rss.csv, then prints the memory curve and each
# node's latency per window of 1000 calls (p50, p99) from OUT/stats.json: memory must level off
# once the room has been seen, and p99 must not drift.
set -euo pipefail
frames=${1:-10000}
out=${2:-/tmp/relume_long_run}
shift $(($# < 2 ? $# : 2))
root=$(cd "$(dirname "$0")/.." && pwd)
relume=${RELUME:-$root/build/relume}
mkdir -p "$out"
"$relume" run "$root/launch/long_run.yaml" frames="$frames" out="$out" "$@" \
  --stats "$out/stats.json" -q 2>"$out/stderr.txt" &
pid=$!
start=$(date +%s.%N)
echo "t_s,rss_mb" >"$out/rss.csv"
while kill -0 "$pid" 2>/dev/null; do
  rss_kb=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  [ -n "$rss_kb" ] && echo "$(awk -v a="$(date +%s.%N)" -v b="$start" 'BEGIN {printf "%.1f", a - b}'),$((rss_kb / 1024))" >>"$out/rss.csv"
  sleep 1
done
wait "$pid" || { echo "relume failed:"; cat "$out/stderr.txt"; exit 1; }
python3 - "$out" <<'PY'
import csv, json, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/rss.csv")))
print("memory (RSS, MB) at each tenth of the run:")
for k in range(11):
    r = rows[min(len(rows) - 1, k * (len(rows) - 1) // 10)]
    print(f"  t = {float(r['t_s']):7.1f} s  {int(r['rss_mb']):6d} MB")
stats = json.load(open(f"{out}/stats.json"))
print(f"wall {stats['wall_s']:.1f} s")
for n in stats["nodes"]:
    w = n["processing_ms"].get("windows", [])
    if not w:
        continue
    print(f"{n['name']}: {n['calls']} calls; per 1000 calls, p50 / p99 ms:")
    print("  " + "  ".join(f"{x['p50']:.1f}/{x['p99']:.1f}" for x in w))
PY
