#!/usr/bin/env bash
# A second round of the preview schedule's search, from the shipped preview table:
# docs/src/results/adaptive-round2.md and docs/preview-round2.toml. For each master seed in
# SEEDS, runs `quadcpg optimize --preset frontier-preview` with every bound, the gains' and the
# schedule's Δ alike, narrowed to ±10% of its range about FROM's value (start = "center", so the
# search starts at FROM, schedule included). The run whose own held-out test (the campaign's
# test split, which the study's sets are not) scores highest is the one shipped: its choice sees
# none of the sets below. Every run, FROM and docs/frontier-best.toml are then scored on the
# study's held-out set (EPISODES episodes of the frontier distribution, seed 1000, as
# scripts/adaptive.sh and scripts/ceiling.sh score) and on a second set no script used before
# (seed 2000); the shipped table also on the paper's terrains and the frontier's hardest, 64
# starts each, and its envelope (128 starts per point). About 15 minutes on 2 cores.
# Usage: scripts/adaptive-round2.sh OUT [path/to/quadcpg]
#   SEEDS="1 2" FROM=docs/preview-best.toml EPISODES=2000 ENVELOPE=1
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: scripts/adaptive-round2.sh OUT [path/to/quadcpg]}
Q=$(realpath "${2:-target/release/quadcpg}")
[ -x "$Q" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 2; }
SEEDS=${SEEDS:-"1 2"}
FROM=${FROM:-docs/preview-best.toml}
EPISODES=${EPISODES:-2000}
ENVELOPE=${ENVELOPE:-1}
mkdir -p "$OUT/scores"
"$Q" optimize --print-default --preset frontier > "$OUT/frontier.toml"
for s in $SEEDS; do
    dir="$OUT/round2-seed$s"
    [ -s "$dir/best.toml" ] && continue
    "$Q" optimize --print-default --preset frontier-preview | sed -e "s/^seed = .*/seed = $s/" \
        > "$dir.toml"
    python3 scripts/narrow.py "$dir.toml" "$FROM" --schedule
    rm -rf "$dir"
    start=$(date +%s)
    "$Q" optimize "$dir.toml" --out "$dir" --backend cpu --json > "$dir.json"
    echo "$(( $(date +%s) - start ))" > "$dir.seconds"
    echo "round 2 seed $s: campaign in $(cat "$dir.seconds") s" >&2
done
# The run to ship, by its own held-out test only.
pick=$(python3 - "$OUT" $SEEDS <<'PICK'
import json, sys
out, seeds = sys.argv[1], sys.argv[2:]
own = lambda s: json.load(open(f"{out}/round2-seed{s}.json"))["held_out"][0]["score"]["success_rate"]
print(max(seeds, key=own))
PICK
)
score() { # score NAME FILE SEED: OUT/scores/NAME-SEED.json
    [ -s "$OUT/scores/$1-$3.json" ] && return 0
    "$Q" evaluate --gains "$2" --campaign "$OUT/frontier.toml" --episodes "$EPISODES" \
        --seed "$3" --no-table1 --backend cpu --json > "$OUT/scores/$1-$3.tmp"
    mv "$OUT/scores/$1-$3.tmp" "$OUT/scores/$1-$3.json"
}
: > "$OUT/table1.toml"
for set in 1000 2000; do
    score table1 "$OUT/table1.toml" $set
    score frontier-best docs/frontier-best.toml $set
    score from "$FROM" $set
    for s in $SEEDS; do score "round2-seed$s" "$OUT/round2-seed$s/best.toml" $set; done
done
. scripts/stamp.sh
{
    echo "# The preview table, second round: gains and a schedule that follow the robot's pitch, stumbles,"
    echo "# load shift and the ground ahead. Written by scripts/adaptive-round2.sh (commit $rev) from its run"
    echo "# round2-seed$pick, a search narrowed about $FROM (docs/src/results/adaptive-round2.md has its"
    echo "# held-out scores, its terrains and its envelope)."
    cat "$OUT/round2-seed$pick/best.toml"
} > docs/preview-round2.toml
: > "$OUT/terrains.txt"
for t in flat slope:12 slope:-12 step:0.03 bumps:0.03 course step:0.06 bumps:0.05 slope:-20 drop:0.06; do
    for g in round2=docs/preview-round2.toml "preview-best=$FROM"; do
        rate=$("$Q" simulate --terrain "$t" --batch 64 --seed 3 --duration 20 --gains "${g#*=}" \
            --backend cpu --json | python3 -c "import json,sys; print(json.load(sys.stdin)['summary']['success_rate'])")
        echo "$t|${g%%=*}|$rate" >> "$OUT/terrains.txt"
    done
done
# The climb: one start up 20° (instance 0 of `simulate --terrain slope:20`), each table's trace,
# summarised over 1.5–3.5 s, on the slope before either table falls or reaches the top.
for g in round2=docs/preview-round2.toml "preview-best=$FROM"; do
    "$Q" simulate --terrain slope:20 --duration 10 --gains "${g#*=}" --backend cpu \
        --trace "$OUT/climb-${g%%=*}.csv" > /dev/null
done
if [ "$ENVELOPE" = 1 ] && [ ! -s "$OUT/envelope.json" ]; then
    "$Q" experiment envelope --gains round2=docs/preview-round2.toml --gains "preview=$FROM" \
        --starts 128 --points 8 --duration 20 --seed 0 --backend cpu --json > "$OUT/envelope.tmp"
    mv "$OUT/envelope.tmp" "$OUT/envelope.json"
fi
CMD="scripts/adaptive-round2.sh OUT (SEEDS=\"$SEEDS\" FROM=$FROM EPISODES=$EPISODES)" PICK="$pick" \
FROM="$FROM" SEEDS="$SEEDS" REV="$rev" MACHINE="$machine" python3 - "$OUT" \
    > docs/src/results/adaptive-round2.md <<'PY'
import json, os, sys
out = sys.argv[1]
E = os.environ
seeds = E["SEEDS"].split()
sc = lambda n, s: json.load(open(f"{out}/scores/{n}-{s}.json"))
print(f"<!-- written by {E['CMD']}; commit {E['REV']}; {E['MACHINE']} -->")
print("# The preview schedule, a second round\n")
print(f"A search of the preview schedule narrowed about the shipped preview table (`{E['FROM']}`): "
      "`--preset frontier-preview`'s 19 gains and 20 Δ, each bound narrowed to ±10% of its range "
      "about that table's value, the search starting there. The first round "
      "([adaptive.md](adaptive.md)) narrowed the gains only, about the best fixed table, and "
      "searched the schedule from zero. Each run spent 80,000 search episodes. The run shipped "
      f"as [`docs/preview-round2.toml`](../../preview-round2.toml) is seed {E['PICK']}, chosen by "
      "its campaign's own held-out test, which none of the sets below is.\n")
t1 = sc("table1", 1000)
fams = [f["family"] for f in t1["families"]]
for s_, what in [(1000, "The study's held-out set"), (2000, "A second held-out set")]:
    r0 = sc("table1", s_)
    print(f"## {what}: seed {s_}\n")
    print(f"{r0['episodes']} episodes of the frontier distribution (set {r0['scenario_hash']}), a "
          "knee on the ground a fall.\n")
    print("| table | success | Wilson 95% | fell | " + " | ".join(fams) + " |")
    print("|---|---|---|---|" + "---|" * len(fams))
    def row(name, r):
        fr = {f["family"]: f["success_rate"] for f in r["families"]}
        cells = " | ".join(f"{100 * fr[f]:.0f}%" for f in fams)
        print(f"| {name} | **{100 * r['success_rate']:.1f}%** ({r['successes']}/{r['episodes']}) | "
              f"[{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}] | {100 * r['fell_rate']:.1f}% | {cells} |")
    row("Table 1", r0)
    row("best fixed (`docs/frontier-best.toml`)", sc("frontier-best", s_))
    row(f"first round (`{E['FROM']}`)", sc("from", s_))
    for s in seeds:
        secs = open(f"{out}/round2-seed{s}.seconds").read().strip()
        mark = " (shipped)" if s == E["PICK"] else ""
        row(f"second round, seed {s}{mark}, {secs} s", sc(f"round2-seed{s}", s_))
    print()
print("The targets were 88.6% for the proprioceptive schedule (the oracle that picks the best "
      "fixed table per family, [frontier-ceiling.md](frontier-ceiling.md)) and 92% with the "
      "preview.\n")
print("## Terrains\n")
print("64 starts each (seed 3, 20 s, `quadcpg simulate --batch 64 --seed 3 --gains FILE`), a "
      "knee on the ground a fall:\n")
rows = [l.strip().split("|") for l in open(f"{out}/terrains.txt") if l.strip()]
labels = list(dict.fromkeys(r[1] for r in rows))
print("| terrain | " + " | ".join(labels) + " |")
print("|---|" + "---|" * len(labels))
for t in dict.fromkeys(r[0] for r in rows):
    cells = {r[1]: r[2] for r in rows if r[0] == t}
    print(f"| {t} | " + " | ".join(f"{100 * float(cells[l]):.0f}%" for l in labels) + " |")
print("\n## The climb\n")
print("One start up 20° (`quadcpg simulate --terrain slope:20 --duration 10 --gains FILE --trace "
      "T.csv`, instance 0), each table's signals and scheduled gains as the controller ran them, "
      "averaged over 1.5–3.5 s, on the slope before either table falls or reaches the top; "
      "\"hips at the limit\" counts the samples where a hip's torque is within 0.01 N·m of the "
      "model's 2 N·m:\n")
import csv
keys = [("speed m/s", "qd_x"), ("pitch rad", "sensed_pitch"), ("rise m", "sensed_preview_rise"),
        ("u0", "gain_u0"), ("τ s", "gain_tau"), ("p_e N·m", "gain_p_e"), ("k_tsr", "gain_k_tsr"),
        ("knee swing gain", "gain_knee_swing_gain"), ("knee swing offset", "gain_knee_swing_offset")]
print("| table | " + " | ".join(k for k, _ in keys) + " | hips at the limit | the run |")
print("|---|" + "---|" * (len(keys) + 2))
for label in ["round2", "preview-best"]:
    rows = list(csv.DictReader(open(f"{out}/climb-{label}.csv")))
    win = [r for r in rows if 1.5 <= float(r["time"]) <= 3.5]
    mean = lambda k: sum(float(r[k]) for r in win) / len(win)
    hips = [h for h in rows[0] if h.endswith("_hip_torque")]
    sat = sum(abs(float(r[h])) >= 1.99 for r in win for h in hips) / (len(win) * len(hips))
    end = rows[-1]
    fate = (f"up to x = {float(end['q_x']):.2f} m in 10 s" if float(end["time"]) >= 9.99
            else f"falls at {float(end['time']):.2f} s, x = {float(end['q_x']):.2f} m")
    fmt = lambda v: f"{v:.3f}" if abs(v) < 1 else f"{v:.2f}"
    print(f"| {label} | " + " | ".join(fmt(mean(k)) for _, k in keys)
          + f" | {100 * sat:.0f}% | {fate} |")
if os.path.exists(f"{out}/envelope.json"):
    v = json.load(open(f"{out}/envelope.json"))
    print("\n## Envelope\n")
    print("`quadcpg experiment envelope --gains round2=docs/preview-round2.toml --gains "
          f"preview={E['FROM']} --starts 128 --points 8 --seed 0`, {v['starts']} starts per "
          "point. An edge's [interval] is where the points' Wilson bounds cross; `≥ x`: the "
          "curve holds to the grid's end.\n")
    sys.path.insert(0, "scripts")
    from envelope_edges import print_edges
    print_edges(v, brackets=False)
PY
echo "adaptive-round2.sh: wrote docs/src/results/adaptive-round2.md and docs/preview-round2.toml" >&2
