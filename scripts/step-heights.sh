#!/usr/bin/env bash
# Step height against reflex set: success, falls and stalls (standing, not across at 20 s) of
# 256 starts per cell (seed 101), the README's "Higher steps" table. About 3 minutes on 2 cores.
# Usage: scripts/step-heights.sh [path/to/quadcpg]
set -euo pipefail
bin=${1:-target/release/quadcpg}
[ -x "$bin" ] || bin=target/debug/quadcpg
printf '| step | reflexes | crossed | fell | stalled |\n|---|---|---|---|---|\n'
for h in 0.02 0.03 0.04 0.05; do
  for r in tsr tsr,vsr tsr,vsr,tr tsr,vsr,tr,er tsr,vsr,tr,fr all; do
    "$bin" simulate --terrain "step:$h" --reflexes "$r" --batch 256 --seed 101 --duration 20 \
      --backend cpu --json 2>/dev/null | python3 -c '
import json, sys
h, r = sys.argv[1], sys.argv[2]
ins = json.load(sys.stdin)["instances"]
n = len(ins)
ok = sum(i["success"] for i in ins)
fell = sum((not i["success"]) and (i["fell"] or i["diverged"]) for i in ins)
pct = lambda k: f"{100 * k / n:.0f}%"
print(f"| {float(h) * 100:.0f} cm | {r} | {pct(ok)} | {pct(fell)} | {pct(n - ok - fell)} |")
' "$h" "$r"
  done
done
