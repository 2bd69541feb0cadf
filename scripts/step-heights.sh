#!/usr/bin/env bash
# Step height against reflex set: crossed, fell and stalled (standing, not across at 20 s) of
# 256 starts per cell (seed 101): the README's "More starts, and higher steps" table, from one
# `experiment ablation` batch. About 11 s on 2 cores with a release build (85 s with the
# debug profile's binary).
# Usage: scripts/step-heights.sh [path/to/quadcpg]
set -euo pipefail
bin=${1:-target/release/quadcpg}
[ -x "$bin" ] || bin=target/debug/quadcpg
args=()
for h in 0.02 0.03 0.04 0.05; do args+=(--terrain "step:$h"); done
for r in tsr tsr,vsr tsr,vsr,tr tsr,vsr,tr,er tsr,vsr,tr,fr all; do args+=(--reflex-set "$r"); done
"$bin" experiment ablation --starts 256 --seed 101 --duration 20 --backend cpu "${args[@]}" \
  --json | python3 -c '
import json, sys
out = json.load(sys.stdin)
cells = {(r["terrain"], r["reflexes"]): r for r in out["rows"]}
pct = lambda x: f"{100 * x:.0f}"
print("| step | " + " | ".join(out["reflex_sets"]) + " |")
print("|---|" + "---|" * len(out["reflex_sets"]))
for t in out["terrains"]:
    row = []
    for s in out["reflex_sets"]:
        c = cells[(t, s)]
        ok, stalled = c["success_rate"], c["stalled_rate"]
        fell = 1 - ok - stalled  # falls and divergences
        row.append(pct(ok) + " / " + pct(fell) + " / " + pct(stalled) + "%")
    cm = 100 * float(t.split(":")[1])
    print("| %.0f cm | " % cm + " | ".join(row) + " |")
'
