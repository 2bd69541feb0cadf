#!/usr/bin/env bash
# The frontier's ceiling on the model's own robot: how much of the default (frontier) campaign's
# held-out distribution any table found crosses. For each family of FAMILIES, a specialist: the
# default campaign searched on that family alone (the same 19 values, budget and seed; every other
# family removed). Then every table (the specialists, the tables given on the command line, Table
# 1) is scored on ONE fixed held-out set of the whole frontier distribution, the study's
# (`quadcpg evaluate --seed HELDOUT_SEED`), and the ceiling is the best rate any of them reaches
# on each family, weighted by the family's episodes. No single table reaches it: it is an upper
# bound, per family, on what the search has found, and the gap to 85% says how much of the
# distribution lies past every table's reach. Then the envelope (128 starts and 8 points a family,
# as frontier.md's; the knee rule) of each specialist beside the frontier table,
# docs/frontier-best.toml: how far a table reaches on one family when it is tuned for that family
# alone. Writes PAGE and ships the specialists of SHIP (default "step bumps") as
# docs/specialists/FAMILY-best.toml.
#
#   scripts/ceiling.sh [OUT_DIR] [TABLE.toml ...]
#   e.g. scripts/optimizer-study.sh --preset frontier study-frontier &&
#        scripts/ceiling.sh ceiling study-frontier/seed-*/best.toml docs/frontier-best.toml
#   FAMILIES=step PAIRS=step+slope_down SHIP= REPEAT_SEEDS= \
#        PAGE=docs/src/results/frontier-ceiling-pair.md \
#        scripts/ceiling.sh pair docs/frontier-best.toml
#
# Environment: QUADCPG (the binary; default target/release/quadcpg, built if missing), FAMILIES
# (default "slope_up step bumps push course pair", the families the generalists score lowest on),
# BUDGET (search episodes per specialist, default the default campaign's), EPISODES (held-out
# episodes, default 2000), HELDOUT_SEED (default 1000, the study's), SEED (the specialists' master
# seed, default 1), REPEAT_SEEDS (more master seeds for the shipped specialists, default 2; empty
# for none), SHIP (empty for none), PAIRS (specialists of two families at once, "A+B", e.g.
# "step+slope_down": whether one table keeps both; default none), STARTS (the envelope's starts
# per point, default 128), PAGE (the page written, default
# docs/src/results/frontier-ceiling.md). A finished specialist in OUT_DIR is reused. About 3
# minutes per specialist on a 2-core machine. Needs python3 (standard library only).
set -euo pipefail
OUT=$(realpath -m "${1:-ceiling}")
shift || true
TABLES=()
for t in "$@"; do TABLES+=("$(realpath "$t")"); done
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
cd "$(dirname "$0")/.."
FAMILIES=${FAMILIES:-"slope_up step bumps push course pair"}
EPISODES=${EPISODES:-2000}
HELDOUT_SEED=${HELDOUT_SEED:-1000}
SEED=${SEED:-1}
STARTS=${STARTS:-128}
SHIP=${SHIP-"step bumps"}
REPEAT_SEEDS=${REPEAT_SEEDS-2}
PAIRS=${PAIRS:-}
BUDGET=${BUDGET:-}
PAGE=${PAGE:-docs/src/results/frontier-ceiling.md}
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
mkdir -p "$OUT/scores"
"$Q" optimize --print-default --preset frontier > "$OUT/default.toml"
# The held-out distribution is the default's whole; a specialist keeps one family of it, has no
# envelope or test stage of its own (every table is scored on the shared set instead).
specialist() { # specialist FAMILY SEED NAME: the campaign searched on FAMILY alone, OUT/NAME
    local f=$1 seed=$2 dir="$OUT/$3"
    if [ -s "$dir/best.toml" ]; then
        echo "$3: done already" >&2
        return
    fi
    rm -rf "$dir"
    python3 - "$OUT/default.toml" "$f" "$seed" "$BUDGET" > "$dir.toml" <<'EOF'
import sys
path, family, seed, budget = sys.argv[1:5]
text = open(path).read()
head, *blocks = text.split("[[scenarios.families]]")
tail = blocks[-1].split("\n[selection]", 1)
blocks[-1], rest = tail[0], "\n[selection]" + tail[1]
kinds = family.split("+")
kept = [b for b in blocks if any(f'kind = "{k}"' in b for k in kinds)]
if len(kept) != len(kinds):
    sys.exit(f"ceiling.sh: not every family of {family!r} is in the default campaign")
out = []
skip = False
kept_text = "".join("[[scenarios.families]]" + b for b in kept)
for line in (head + kept_text + rest).splitlines(keepends=True):
    if line.startswith("["):
        skip = line.strip() == "[report.envelope]"
    if skip:
        continue
    if line.startswith("name = "):
        line = f'name = "frontier-{family}-specialist"\n'
    elif line.startswith("seed = "):
        line = f"seed = {seed}\n"
    elif line.startswith("test_episodes = "):
        line = "test_episodes = 0\n"
    elif budget and line.startswith("episodes = "):
        line = f"episodes = {budget}\n"
    out.append(line)
sys.stdout.write("".join(out))
EOF
    local start
    start=$(date +%s)
    "$Q" optimize "$dir.toml" --out "$dir" --backend cpu --json > "$dir.json"
    echo "$3: campaign in $(( $(date +%s) - start )) s" >&2
}
for f in $FAMILIES $PAIRS; do specialist "$f" "$SEED" "specialist-$f"; done
# The shipped specialists again from other master seeds: their reach is not one search's luck.
for f in $SHIP; do
    for s in $REPEAT_SEEDS; do specialist "$f" "$s" "specialist-$f-seed$s"; done
done
: > "$OUT/table1.toml"   # an empty gain table: every gain at its Table 1 value
score() { # score NAME FILE: the table's held-out result, OUT/scores/NAME.json
    "$Q" evaluate --gains "$2" --campaign "$OUT/default.toml" --episodes "$EPISODES" \
        --seed "$HELDOUT_SEED" --no-table1 --backend cpu --json > "$OUT/scores/$1.tmp"
    mv "$OUT/scores/$1.tmp" "$OUT/scores/$1.json"
}
: > "$OUT/tables.txt"
score table1 "$OUT/table1.toml"
echo "table1 Table 1" >> "$OUT/tables.txt"
for f in $FAMILIES $PAIRS; do
    score "specialist-$f" "$OUT/specialist-$f/best.toml"
    echo "specialist-$f the ${f//+/ and } specialist" >> "$OUT/tables.txt"
done
for f in $SHIP; do
    for s in $REPEAT_SEEDS; do
        score "specialist-$f-seed$s" "$OUT/specialist-$f-seed$s/best.toml"
        echo "specialist-$f-seed$s the $f specialist, master seed $s" >> "$OUT/tables.txt"
    done
done
k=0
for t in "${TABLES[@]}"; do
    k=$((k + 1))
    score "table-$k" "$t"
    label=${t#"$PWD/"}
    case "$t" in # an optimizer-study.sh seed's tables
        */seed-*/best.toml) label="the study's CMA-ES, seed $(basename "$(dirname "$t")" | cut -d- -f2)" ;;
        */seed-*/random.toml) label="the study's random search, seed $(basename "$(dirname "$t")" | cut -d- -f2)" ;;
    esac
    echo "table-$k $label" >> "$OUT/tables.txt"
done
env_args=()
for f in $FAMILIES $PAIRS; do env_args+=(--gains "$f=$OUT/specialist-$f/best.toml"); done
"$Q" experiment envelope "${env_args[@]}" --gains frontier=docs/frontier-best.toml \
    --starts "$STARTS" --points 8 --knee-falls --backend cpu > "$OUT/envelope.txt"
# The shipped specialists near their edge, on more starts than the envelope's: simulate's
# success rate (a knee on the ground a fall) and its Wilson interval, 512 starts (seed 7).
: > "$OUT/fine.txt"
for f in $SHIP; do
    case "$f" in
        step) sizes="0.045 0.0486 0.052 0.056 0.06 0.0614 0.064 0.068" ;;
        bumps) sizes="0.045 0.048 0.05 0.052 0.055 0.058" ;;
        *) continue ;;
    esac
    for h in $sizes; do
        for s in "$SEED" $REPEAT_SEEDS; do
            name=specialist-$f-seed$s
            [ "$s" = "$SEED" ] && name=specialist-$f
            rate=$("$Q" simulate --terrain "$f:$h" --gains "$OUT/$name/best.toml" --batch 512 \
                --seed 7 --duration 20 --backend cpu --knee-falls --json |
                python3 -c "import json, sys; s = json.load(sys.stdin)['summary']
print(s['success_rate'], *s['ci95'])")
            echo "$f $s $h $rate" >> "$OUT/fine.txt"
        done
    done
done
# How the step specialist lifts its feet: the fore leg's largest hip and knee angles in swing on
# flat ground (one start, 2-8 s), beside Table 1's and the frontier table's.
: > "$OUT/swing.txt"
for g in table1 frontier step; do
    args=(simulate --terrain flat --duration 8 --backend cpu --trace "$OUT/trace-$g.csv")
    [ "$g" = frontier ] && args+=(--gains docs/frontier-best.toml)
    [ "$g" = step ] && args+=(--gains "$OUT/specialist-step/best.toml")
    "$Q" "${args[@]}" > /dev/null
    python3 - "$OUT/trace-$g.csv" "$g" >> "$OUT/swing.txt" <<'PY'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if 2.0 <= float(r["time"]) <= 8.0]
print(sys.argv[2], max(float(r["q_LF_hip"]) for r in rows), max(float(r["q_LF_knee"]) for r in rows))
PY
done
# The straight line in gain space from the frontier table (0) to the step specialist (1), each
# point scored on the held-out set: whether a table between them keeps both.
python3 - docs/frontier-best.toml "$OUT/specialist-step/best.toml" "$OUT/line" <<'PY'
import os, sys
def gains(path):
    out = {}
    for line in open(path):
        line = line.split("#")[0].strip()
        if "=" in line:
            k, v = line.split("=", 1)
            out[k.strip()] = float(v)
    return out
a, b = gains(sys.argv[1]), gains(sys.argv[2])
os.makedirs(sys.argv[3], exist_ok=True)
for i in range(11):
    t = i / 10
    with open(f"{sys.argv[3]}/{i}.toml", "w") as f:
        f.writelines(f"{k} = {(1 - t) * a[k] + t * b.get(k, a[k])!r}\n" for k in a)
PY
for i in $(seq 0 10); do score "line-$i" "$OUT/line/$i.toml"; done
. scripts/stamp.sh
mkdir -p docs/specialists
for f in $SHIP; do
    {
        echo "# The $f specialist: the default (frontier) campaign searched on its $f family alone, for the"
        echo "# model's own robot. Written by scripts/ceiling.sh; its reach (and what it gives up) is in"
        echo "# docs/src/results/frontier-ceiling.md."
        cat "$OUT/specialist-$f/best.toml"
    } > "docs/specialists/$f-best.toml"
done
budget=$(grep -m1 '^episodes = ' "$OUT/specialist-${FAMILIES%% *}.toml" | cut -d' ' -f3)
Q="$Q" python3 - "$OUT" "$FAMILIES" "$rev" "$machine" "$budget" "$EPISODES" "$HELDOUT_SEED" "$SEED" \
    "$*" "$STARTS" "$SHIP" "$REPEAT_SEEDS" "$PAIRS" > "$PAGE.tmp" <<'EOF'
import json, os, subprocess, sys
out, families, rev, machine, budget, episodes, hseed, seed, args, starts, ship, repeat, pairs = sys.argv[1:14]
families = families.split()
names = [line.split(" ", 1) for line in open(f"{out}/tables.txt").read().splitlines()]
scores = {n: json.load(open(f"{out}/scores/{n}.json")) for n, _ in names}
label = dict(names)
fam_rows = scores["table1"]["families"]
fams = [r["family"] for r in fam_rows]
n_f = {r["family"]: r["episodes"] for r in fam_rows}
N = sum(n_f.values())
rate = {n: {r["family"]: r["success_rate"] for r in s["families"]} for n, s in scores.items()}
generalists = [n for n, _ in names if n.startswith("table-")]

def wilson(k, n):
    """The tool's own Wilson 95% interval (`quadcpg docs wilson`), as every table reports it."""
    out = subprocess.run([os.environ["Q"], "docs", "wilson", str(k), str(n)], check=True,
                         capture_output=True, text=True).stdout
    return tuple(json.loads(out)["ci95"])

def pct(x):
    return f"{100 * x:.1f}%"

n_args = len(args.split())
print(f"<!-- written by scripts/ceiling.sh OUT_DIR with {n_args} tables (named in the last table) "
      f"(FAMILIES=\"{' '.join(families)}\" PAIRS=\"{pairs}\" SEED={seed}); commit {rev}; {machine} -->")
if pairs.split():
    print(f"# Families searched together on the 2 N·m robot: {', '.join(pairs.split())}")
else:
    print("# The frontier's ceiling on the 2 N·m robot")
print()
print(f"Written by `scripts/ceiling.sh`. Every table is scored on one fixed held-out set of the "
      f"default (frontier) campaign's whole distribution: {N} episodes (seed {hseed}, the "
      f"optimiser study's), none of which any search saw. A *specialist* is the default campaign "
      f"searched on one family alone ("
      + ("a pair specialist, A+B, on two; " if pairs.split() else "")
      + f"the same 19 values, {budget} episodes, master seed {seed}"
      + (f"; the shipped ones, {', '.join(ship.split())}, again from seed "
         f"{', '.join(repeat.split())}" if ship.split() and repeat.split() else "")
      + "). "
      f"The *best* column is the highest rate any table below reaches on that family: no one "
      f"table reaches every family's best at once, so their weighted sum is an upper bound on "
      f"what the tables found score, not a table's score.")
print()
head = "| family | episodes | Table 1 | best generalist | its specialist | best of all |"
print(head)
print("| --- | --- | --- | --- | --- | --- |")
best_total = 0.0
for f in fams:
    g = max((rate[n][f] for n in generalists), default=float("nan"))
    sp = rate.get(f"specialist-{f}", {}).get(f)
    b = max(rate[n][f] for n in rate)
    best_total += b * n_f[f]
    print(f"| {f} | {n_f[f]} | {pct(rate['table1'][f])} | {pct(g) if generalists else '—'} | "
          f"{pct(sp) if sp is not None else '—'} | {pct(b)} |")
ceiling = best_total / N
lo, hi = wilson(round(best_total), N)
print(f"| **all, weighted** | {N} | {pct(scores['table1']['success_rate'])} | "
      f"{pct(max(scores[n]['success_rate'] for n in generalists)) if generalists else '—'} | | "
      f"**{pct(ceiling)}** |")
print()
print(f"The ceiling: **{pct(ceiling)}** (as if one table scored every family's best; Wilson 95% "
      f"[{lo:.3f}, {hi:.3f}] as a rate on {N} episodes, and biased upward, being a maximum over "
      f"{len(rate)} tables on each family).")
print()
print("Each table on the whole held-out set:")
print()
print("| table | held out | Wilson 95% |")
print("| --- | --- | --- |")
for n, l in names:
    s = scores[n]
    print(f"| {l} | {pct(s['success_rate'])} | [{s['ci95'][0]:.3f}, {s['ci95'][1]:.3f}] |")
print()
print(f"## How far each specialist reaches")
print()
print(f"`quadcpg experiment envelope` with each specialist and the frontier table "
      f"(`docs/frontier-best.toml`), {starts} starts per point, a knee on the ground a fall: "
      f"success against the severity of each family, and each curve's 90% and 50% edges. "
      f"Shipped as `docs/specialists/FAMILY-best.toml`: {', '.join(ship.split()) or 'none'}.")
print()
print("```text")
print(open(f"{out}/envelope.txt").read().rstrip())
print("```")
print()
print("How the step specialist lifts its feet: the left fore leg's largest hip and knee angles "
      "(rad) on flat ground, one start, 2–8 s (`quadcpg simulate --terrain flat --duration 8 "
      "--trace FILE`):")
print()
print("| table | hip, largest | knee, largest |")
print("| --- | --- | --- |")
names_sw = {"table1": "Table 1", "frontier": "the frontier table", "step": "the step specialist"}
for line in open(f"{out}/swing.txt").read().splitlines():
    g, hip, knee = line.split()
    print(f"| {names_sw[g]} | {float(hip):.2f} | {float(knee):.2f} |")
print()
print("The straight line in gain space from the frontier table (0) to the step specialist (1), "
      "each point on the same held-out set: the whole set, and the families that move most.")
print()
print("| along the line | held out | step | slope down | course | bumps |")
print("| --- | --- | --- | --- | --- | --- |")
for i in range(11):
    sc = json.load(open(f"{out}/scores/line-{i}.json"))
    fr = {r["family"]: r["success_rate"] for r in sc["families"]}
    print(f"| {i / 10:.1f} | {pct(sc['success_rate'])} | {pct(fr['step'])} | "
          f"{pct(fr['slope_down'])} | {pct(fr['course'])} | {pct(fr['bumps'])} |")
fine = [line.split() for line in open(f"{out}/fine.txt").read().splitlines()]
if fine:
    print()
    print("The shipped specialists near their edges on more starts (`quadcpg simulate --terrain "
          "FAMILY:H --batch 512 --seed 7 --duration 20 --knee-falls`; the envelope's grid has 128 "
          "starts a point, whose intervals are ±6 points wide):")
    print()
    print("| specialist | master seed | terrain | success (512 starts) | Wilson 95% |")
    print("| --- | --- | --- | --- | --- |")
    for f, sd, h, r, lo, hi in fine:
        lo, hi = float(lo), float(hi)
        print(f"| {f} | {sd} | `{f}:{h}` ({100 * float(h):.2f} cm) | {pct(float(r))} | "
              f"[{lo:.3f}, {hi:.3f}] |")
EOF
mv "$PAGE.tmp" "$PAGE"
echo "ceiling.sh: wrote $PAGE" >&2
