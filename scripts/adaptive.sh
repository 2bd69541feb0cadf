#!/usr/bin/env bash
# The adaptive controllers against the best fixed table, on the study's held-out set:
# docs/src/results/adaptive.md. For each preset P in PRESETS (frontier-adaptive: the gains follow
# the robot's pitch, stumbles and load shift; frontier-preview: and the ground's rise and
# roughness ahead) and each master seed in SEEDS, runs `quadcpg optimize --preset P` with that
# seed (80,000 episodes), then scores every best.toml, docs/frontier-best.toml (the best fixed
# table of 27 searches) and Table 1 on one held-out set that no search saw: the frontier preset's
# distribution, EPISODES episodes from seed HELDOUT_SEED (as scripts/ceiling.sh scores the oracle
# of fixed tables), a knee on the ground a fall. A finished run in OUT is reused.
# FROM=best starts each search from the fixed best table instead of Table 1: every gain's bounds
# narrowed to ±10% of its range about the table's value (start = "center", so the search starts
# at the table with a zero schedule); its runs are named P-from-best. About 5 minutes per run on
# 2 cores.
# Usage: scripts/adaptive.sh OUT [path/to/quadcpg]
#   SEEDS="1 2" PRESETS="frontier-adaptive frontier-preview" FROM=table1|best EPISODES=2000
#   HELDOUT_SEED=1000
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: scripts/adaptive.sh OUT [path/to/quadcpg]}
Q=$(realpath "${2:-target/release/quadcpg}")
[ -x "$Q" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 2; }
SEEDS=${SEEDS:-"1 2"}
PRESETS=${PRESETS:-"frontier-adaptive frontier-preview"}
FROM=${FROM:-table1}
EPISODES=${EPISODES:-2000}
HELDOUT_SEED=${HELDOUT_SEED:-1000}
mkdir -p "$OUT/scores"
"$Q" optimize --print-default --preset frontier > "$OUT/frontier.toml"
touch "$OUT/runs.txt"   # every run so far in OUT, one per line, in the order they were first run
for p in $PRESETS; do
    for s in $SEEDS; do
        name=$p
        [ "$FROM" = best ] && name=$p-from-best
        dir="$OUT/$name-seed$s"
        grep -qxF "$name $s $dir" "$OUT/runs.txt" || echo "$name $s $dir" >> "$OUT/runs.txt"
        [ -s "$dir/best.toml" ] && continue
        "$Q" optimize --print-default --preset "$p" | sed -e "s/^seed = .*/seed = $s/" > "$dir.toml"
        if [ "$FROM" = best ]; then
            python3 - "$dir.toml" docs/frontier-best.toml <<'NARROW'
import re, sys
camp, table = sys.argv[1], sys.argv[2]
vals = {}
for line in open(table):
    m = re.match(r"^([a-z_0-9]+) = ([-0-9.e]+)", line)
    if m:
        vals[m.group(1)] = float(m.group(2))
out = []
for line in open(camp):
    m = re.match(r"^([a-z_0-9]+) = \[([-0-9.e]+), ([-0-9.e]+)\]", line)
    if line.startswith("start = "):
        line = 'start = "center"\n'
    elif m and m.group(1) in vals:
        lo, hi, v = float(m.group(2)), float(m.group(3)), vals[m.group(1)]
        r = hi - lo
        w = max(min(0.1 * r, v - lo, hi - v), 0.01 * r)
        line = f"{m.group(1)} = [{max(lo, v - w)!r}, {min(hi, v + w)!r}]\n"
    out.append(line)
open(camp, "w").write("".join(out))
NARROW
        fi
        rm -rf "$dir"
        start=$(date +%s)
        "$Q" optimize "$dir.toml" --out "$dir" --backend cpu --json > "$dir.json"
        echo "$p seed $s: campaign in $(( $(date +%s) - start )) s" >&2
        echo "$(( $(date +%s) - start ))" > "$dir.seconds"
    done
done
score() { # score NAME FILE: the table's held-out result, OUT/scores/NAME.json
    [ -s "$OUT/scores/$1.json" ] && return 0
    "$Q" evaluate --gains "$2" --campaign "$OUT/frontier.toml" --episodes "$EPISODES" \
        --seed "$HELDOUT_SEED" --no-table1 --backend cpu --json > "$OUT/scores/$1.tmp"
    mv "$OUT/scores/$1.tmp" "$OUT/scores/$1.json"
}
: > "$OUT/table1.toml"   # an empty gain table: every gain at its Table 1 value
score table1 "$OUT/table1.toml"
score frontier-best docs/frontier-best.toml
while read -r p s dir; do score "$p-seed$s" "$dir/best.toml"; done < "$OUT/runs.txt"
. scripts/stamp.sh
CMD="scripts/adaptive.sh OUT (SEEDS=\"$SEEDS\" EPISODES=$EPISODES HELDOUT_SEED=$HELDOUT_SEED)" \
REV="$rev" MACHINE="$machine" python3 - "$OUT" > docs/src/results/adaptive.md <<'PY'
import json, os, sys
out = sys.argv[1]
sc = lambda n: json.load(open(f"{out}/scores/{n}.json"))
runs = [l.split() for l in open(f"{out}/runs.txt")]
print(f"<!-- written by {os.environ['CMD']}; commit {os.environ['REV']}; {os.environ['MACHINE']} -->")
print("# Adaptive gains against the best fixed table\n")
t1, fx = sc("table1"), sc("frontier-best")
print(f"Every table on one held-out set of the frontier distribution that no search saw: "
      f"{t1['episodes']} episodes, seed {t1['seed']} (set {t1['scenario_hash']}), a knee on the "
      "ground a fall. `frontier-adaptive`'s gains follow the robot's pitch, stumbles and load "
      "shift; `frontier-preview`'s also the ground's rise and roughness ahead of the fore feet; "
      "`-from-best` runs start at the best fixed table, each gain's bounds narrowed to ±10% of its "
      "range about it, and search the schedule from zero. "
      "Each ran 80,000 search episodes from the master seed shown. The targets: 88.6%, the "
      "oracle that picks the best fixed table per family "
      "([frontier-ceiling.md](frontier-ceiling.md)), for the proprioceptive schedule; 92% with "
      "the preview.\n")
fams = [f["family"] for f in t1["families"]]
print("| table | seed | success | Wilson 95% | fell | campaign s | " + " | ".join(fams) + " |")
print("|---|---|---|---|---|---|" + "---|" * len(fams))
def row(name, seed, r, secs):
    fr = {f["family"]: f["success_rate"] for f in r["families"]}
    cells = " | ".join(f"{100 * fr[f]:.0f}%" for f in fams)
    print(f"| {name} | {seed} | **{100 * r['success_rate']:.1f}%** ({r['successes']}/{r['episodes']}) | "
          f"[{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}] | {100 * r['fell_rate']:.1f}% | {secs} | {cells} |")
row("Table 1", "—", t1, "—")
row("best fixed (`docs/frontier-best.toml`)", "—", fx, "—")
for p, s, d in runs:
    secs = open(f"{d}.seconds").read().strip() if os.path.exists(f"{d}.seconds") else "—"
    row(f"`{p}`", s, sc(f"{p}-seed{s}"), secs)
print("\nThe per-family columns are success rates on that family's share of the set "
      f"(about {t1['episodes'] // max(len(fams), 1)} episodes each).")
PY
echo "adaptive.sh: wrote docs/src/results/adaptive.md" >&2
