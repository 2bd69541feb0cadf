#!/usr/bin/env bash
# The reflex ablation of the paper's §4 with Table 1: docs/src/results/ablation.md. Every reflex set on every
# terrain on 16 starts of seeds 5 and 0; the `all` row on 256 starts of seeds 101 and 202 with
# the passive ankle and on the round foot alone (`[ankle] heel = 0.0, toe = 0.0`), with Wilson
# 95% intervals; and 64 starts of seed 77 per terrain through `simulate`. About 2 minutes on
# 2 cores with a release build.
# Usage: scripts/ablation.sh [path/to/quadcpg]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/quadcpg}
[ -x "$bin" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '[ankle]\nheel = 0.0\ntoe = 0.0\n' > "$tmp/round-foot.toml"
for seed in 5 0; do
  "$bin" experiment ablation --seed "$seed" --backend cpu --json > "$tmp/ablation-16-$seed.json"
done
for seed in 101 202; do
  "$bin" experiment ablation --starts 256 --seed "$seed" --backend cpu \
    --json > "$tmp/ablation-256-ankle-$seed.json"
  "$bin" experiment ablation --starts 256 --seed "$seed" --backend cpu \
    --model "$tmp/round-foot.toml" --json > "$tmp/ablation-256-round-$seed.json"
done
for t in flat slope:12 slope:-12 step:0.03 bumps:0.03 course; do
  "$bin" simulate --terrain "$t" --batch 64 --seed 77 --duration 20 --backend cpu --json \
    > "$tmp/simulate-ankle-$t.json"
  "$bin" simulate --terrain "$t" --batch 64 --seed 77 --duration 20 --backend cpu \
    --model "$tmp/round-foot.toml" --json > "$tmp/simulate-round-$t.json"
done
# (The ablation itself is optimizer::ablation, so the stamp counts the optimizer too.)
. scripts/stamp.sh
TMP="$tmp" REV="$rev" MACHINE="$machine" python3 - > docs/src/results/ablation.md <<'PY'
import json, math, os
tmp = os.environ["TMP"]
def load(name):
    return json.load(open(os.path.join(tmp, name)))
first = load("ablation-16-5.json")
print(f"<!-- written by scripts/ablation.sh; commit {os.environ['REV']}; {os.environ['MACHINE']}; "
      f"{first['adapter']} -->")
print("# The reflex ablation (§4)\n")
print("Success (crossed the goal line and still standing 2 s later) with Table 1 unchanged, 20 s "
      "episodes; the CPG phase and a ±5 cm start position drawn from the seed, as in `simulate`. "
      "A start that crosses after 18 s has no 2 s left to stand and counts as a failure.\n")
for seed in (5, 0):
    v = load(f"ablation-16-{seed}.json")
    print(f"## Every reflex set, 16 starts, seed {seed}\n")
    print(f"`quadcpg experiment ablation --seed {seed}`; mean crossing time in brackets.\n")
    print("| reflexes | " + " | ".join(v["terrains"]) + " |")
    print("|---" * (len(v["terrains"]) + 1) + "|")
    for rs in v["reflex_sets"]:
        cells = []
        for t in v["terrains"]:
            r = next(r for r in v["rows"] if r["reflexes"] == rs and r["terrain"] == t)
            time = f" ({r['mean_time_s']:.1f} s)" if r.get("mean_time_s") is not None else ""
            cells.append(f"{100 * r['success_rate']:.0f}%{time}")
        print(f"| {rs} | " + " | ".join(cells) + " |")
    print()
print("## All reflexes, 256 starts, with the passive ankle and on the round foot alone\n")
print("`quadcpg experiment ablation --starts 256 --seed S`, and the same with `--model` of "
      "`[ankle] heel = 0.0, toe = 0.0`: successes of 256, the rate and its Wilson 95% interval.\n")
v = load("ablation-256-ankle-101.json")
terrains = v["terrains"]
print("| all reflexes, 256 starts | " + " | ".join(terrains) + " |")
print("|---" * (len(terrains) + 1) + "|")
for foot, label in (("ankle", "ankle"), ("round", "round foot")):
    for seed in (101, 202):
        v = load(f"ablation-256-{foot}-{seed}.json")
        cells = []
        for t in terrains:
            r = next(r for r in v["rows"] if r["reflexes"] == "all" and r["terrain"] == t)
            k, n = r["successes"], r["starts"]
            if k == n:
                cells.append(f"{k}")
            else:
                lo, hi = r["ci95"]  # the library's Wilson interval (optimizer::objective)
                cells.append(f"{k} ({100 * k / n:.0f}%) [{lo:.2f}, {hi:.2f}]")
        print(f"| {label}, seed {seed} | " + " | ".join(cells) + " |")
print()
print("## All reflexes, 64 other starts (seed 77)\n")
print("`quadcpg simulate --terrain T --batch 64 --seed 77 --duration 20`: successes of 64.\n")
ts = ["flat", "slope:12", "slope:-12", "step:0.03", "bumps:0.03", "course"]
print("| 64 starts, seed 77 | " + " | ".join(ts) + " |")
print("|---" * (len(ts) + 1) + "|")
for foot, label in (("ankle", "ankle"), ("round", "round foot")):
    cells = []
    for t in ts:
        s = load(f"simulate-{foot}-{t}.json")["summary"]
        k = round(s["success_rate"] * s["count"])
        cells.append(f"{k}")
    print(f"| {label} | " + " | ".join(cells) + " |")
PY
echo "wrote docs/src/results/ablation.md"
