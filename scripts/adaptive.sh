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
            python3 scripts/narrow.py "$dir.toml" docs/frontier-best.toml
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
# The mechanism: the highest-scoring run's signals and scheduled gains over one start on a 6 cm
# block (simulate --plot's signals.svg), and its success there and on -20 deg beside the fixed
# table's, 64 starts each (seed 3).
top=$(python3 - "$OUT" <<'TOP'
import json, sys
out = sys.argv[1]
runs = [l.split() for l in open(f"{out}/runs.txt")]
best = max(runs, key=lambda r: json.load(open(f"{out}/scores/{r[0]}-seed{r[1]}.json"))["success_rate"])
print(f"{best[0]}-seed{best[1]} {best[2]}")
TOP
)
read -r top_name top_dir <<< "$top"
rm -rf "$OUT/plot-step"
"$Q" simulate --terrain step:0.06 --duration 8 --gains "$top_dir/best.toml" --backend cpu \
    --plot "$OUT/plot-step" > /dev/null 2>&1
cp "$OUT/plot-step/signals.svg" docs/src/figures/adaptive-step-signals.svg
: > "$OUT/mechanism.txt"
for t in step:0.06 slope:-20; do
    for g in "$top_name=$top_dir/best.toml" "best fixed=docs/frontier-best.toml"; do
        rate=$("$Q" simulate --terrain "$t" --batch 64 --seed 3 --duration 20 --gains "${g#*=}" \
            --backend cpu --json | python3 -c "import json,sys; print(json.load(sys.stdin)['summary']['success_rate'])")
        echo "$t|${g%%=*}|$rate" >> "$OUT/mechanism.txt"
    done
done
cp "$top_dir/best.toml" "$OUT/top.toml"
# The highest-scoring run is shipped when it is a preview table: docs/preview-best.toml, with
# its provenance, and its envelope beside the fixed table's (128 starts per point, seed 0, 8
# points, a knee on the ground a fall).
. scripts/stamp.sh
case "$top_name" in
frontier-preview*)
    {
        echo "# The preview table: gains that follow the robot's pitch, stumbles, load shift and the ground ahead."
        echo "# Written by scripts/adaptive.sh (commit $rev) from its run $top_name (docs/src/results/adaptive.md"
        echo "# has its figures: its held-out score on the study's set, its envelope and its mechanism)."
        cat "$top_dir/best.toml"
    } > docs/preview-best.toml
    "$Q" experiment envelope --gains preview=docs/preview-best.toml --gains fixed=docs/frontier-best.toml \
        --starts 128 --points 8 --duration 20 --seed 0 --backend cpu --json > "$OUT/envelope.json"
    : > "$OUT/paper.txt"
    for t in flat slope:12 slope:-12 step:0.03 bumps:0.03 course; do
        rate=$("$Q" simulate --terrain "$t" --batch 64 --seed 3 --duration 20 --gains docs/preview-best.toml \
            --backend cpu --json | python3 -c "import json,sys; print(json.load(sys.stdin)['summary']['success_rate'])")
        echo "$t|$rate" >> "$OUT/paper.txt"
    done
    ;;
*) rm -f "$OUT/envelope.json" ;;
esac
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
print("\n## The mechanism\n")
top = max(runs, key=lambda r: sc(f"{r[0]}-seed{r[1]}")["success_rate"])
print(f"The highest-scoring run, `{top[0]}` seed {top[1]}, against the best fixed table on 64 "
      "starts (seed 3, 20 s, `quadcpg simulate --batch 64 --seed 3`):\n")
print("| terrain | table | success |")
print("|---|---|---|")
for line in open(f"{out}/mechanism.txt"):
    t, g, r = line.strip().split("|")
    print(f"| {t} | {g} | {100 * float(r):.0f}% |")
print("\nIts schedule (`[schedule]` of its best.toml, Δ per unit of each signal):\n")
print("```toml")
on = False
for line in open(f"{out}/top.toml"):
    if line.startswith("[schedule"):
        on = True
    if on:
        print(line.split("  #")[0].rstrip())
print("```\n")
print("One start on a 6 cm block (`quadcpg simulate --terrain step:0.06 --duration 8 --gains "
      "best.toml --plot DIR`): the signals, and the gains as the controller ran them, the "
      "table's own value dashed.\n")
print("![signals and scheduled gains on a 6 cm block](../figures/adaptive-step-signals.svg)")
if os.path.exists(f"{out}/envelope.json"):
    v = json.load(open(f"{out}/envelope.json"))
    print("\n## The shipped table's envelope\n")
    print("[`docs/preview-best.toml`](../../preview-best.toml) is that run's table. Its 90% and 50% "
          "edges beside the fixed table's and Table 1's (`quadcpg experiment envelope --gains "
          "preview=docs/preview-best.toml --gains fixed=docs/frontier-best.toml --starts 128 "
          f"--points 8 --seed 0`, {v['starts']} starts per point, a knee on the ground a fall). "
          "An edge's [interval] is where the points' Wilson bounds cross; `≥ x`: the curve "
          "holds to the grid's end.\n")
    sys.path.insert(0, "scripts")
    from envelope_edges import print_edges
    print_edges(v, brackets=False)
    print("\nOn the paper's terrains (64 starts each, seed 3, 20 s, `quadcpg simulate --batch 64 "
          "--seed 3 --gains docs/preview-best.toml`): "
          + ", ".join(f"{l.split('|')[0]} {100 * float(l.split('|')[1]):.0f}%"
                      for l in open(f"{out}/paper.txt").read().split()) + ".")

PY
echo "adaptive.sh: wrote docs/src/results/adaptive.md" >&2
