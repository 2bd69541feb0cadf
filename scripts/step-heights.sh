#!/usr/bin/env bash
# Step height against reflex set: crossed, fell and stalled (standing, not across at 20 s) of
# 256 starts per cell (seed 101), one `experiment ablation` batch each with the passive ankle and
# on the round foot alone (`--model` of `[ankle] heel = 0.0, toe = 0.0`):
# docs/src/results/step-heights.md, and spliced between the `step-heights` and
# `step-heights-round-foot` markers of "Reproducing the paper". About 25 s on 2 cores with a
# release build.
# Usage: scripts/step-heights.sh [path/to/quadcpg]
set -euo pipefail
bin=$(realpath "${1:-target/release/quadcpg}")
cd "$(dirname "$0")/.."
[ -x "$bin" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
. scripts/stamp.sh
printf '[ankle]\nheel = 0.0\ntoe = 0.0\n' > "$tmp/round-foot.toml"
args=()
for h in 0.02 0.03 0.04 0.05; do args+=(--terrain "step:$h"); done
for r in tsr tsr,vsr tsr,vsr,tr tsr,vsr,tr,er tsr,vsr,tr,fr all; do args+=(--reflex-set "$r"); done
table() {  # $1: the foot, then any extra arguments
    local foot=$1; shift
    echo "<!-- written by scripts/step-heights.sh ($foot); commit $rev; $machine; crossed / fell / stalled of 256 starts, seed 101 -->"
    echo
    "$bin" experiment ablation --starts 256 --seed 101 --duration 20 --backend cpu "${args[@]}" "$@" \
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
}
table "passive ankle" > "$tmp/ankle.md"
table "round foot" --model "$tmp/round-foot.toml" > "$tmp/round.md"
{
    echo "# Step height against reflex set"
    echo
    echo "## With the passive ankle"
    echo
    cat "$tmp/ankle.md"
    echo
    echo "## On the round foot alone"
    echo
    cat "$tmp/round.md"
} > docs/src/results/step-heights.md
python3 scripts/splice.py step-heights "$tmp/ankle.md"
python3 scripts/splice.py step-heights-round-foot "$tmp/round.md"
cat docs/src/results/step-heights.md
