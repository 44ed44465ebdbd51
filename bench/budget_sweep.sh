#!/usr/bin/env bash
# bench/budget_sweep.sh DATASET OUT [BUDGETS_MB...]: relume evaluate at each learner memory budget
# (default 16 32 64 128, and 0 = none), then one table of estimate PSNR against memory: the
# adaptive and the constant-bandwidth learners under the same budget (matched memory) and the
# voxel volumes of the same runs.
set -euo pipefail
dataset=${1:?usage: bench/budget_sweep.sh DATASET OUT [BUDGETS_MB...]}
out=${2:?usage: bench/budget_sweep.sh DATASET OUT [BUDGETS_MB...]}
shift 2
budgets=("$@")
if [ ${#budgets[@]} -eq 0 ]; then budgets=(16 32 64 128 0); fi
root=$(cd "$(dirname "$0")/.." && pwd)
relume=${RELUME:-$root/build/relume}
mkdir -p "$out"
for mb in "${budgets[@]}"; do
  "$relume" evaluate --dataset "$dataset" --out "$out/budget_$mb" memory_budget_mb="$mb" \
    >"$out/budget_$mb.log" 2>&1 || { tail -20 "$out/budget_$mb.log"; exit 1; }
done
python3 - "$out" "${budgets[@]}" <<'PY'
import json, sys
out, budgets = sys.argv[1], sys.argv[2:]
print(f"{'budget MB':>9}  {'learner':<19} {'PSNR dB':>8} {'coverage':>8} {'memory MB':>9} {'models':>8} {'learn ms':>8}")
voxels = {}
for mb in budgets:
    r = json.load(open(f"{out}/budget_{mb}/report.json"))
    l, last = r["learning"], r["learning"]["curve"][-1]
    print(f"{mb:>9}  {'adaptive':<19} {r['estimate']['psnr_mean']:8.2f} {last.get('coverage_mean', 0):8.3f} "
          f"{l['model_bytes'] / 1e6:9.1f} {l['models']:8d} {l['ms_per_frame_median']:8.1f}")
    for b in r["baselines"]:
        if b["name"] == "constant_bandwidth":
            print(f"{'':>9}  {'constant_bandwidth':<19} {b['psnr_mean']:8.2f} {'':>8} {b['bytes'] / 1e6:9.1f}")
        elif b["name"].startswith("voxels_"):
            voxels[b["name"]] = b
print("voxel volumes (same runs):")
for name, b in sorted(voxels.items(), key=lambda kv: kv[1]["bytes"]):
    print(f"{'':>9}  {name:<19} {b['psnr_mean']:8.2f} {'':>8} {b['bytes'] / 1e6:9.1f}")
PY
