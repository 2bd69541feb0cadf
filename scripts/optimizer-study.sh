#!/usr/bin/env bash
# The optimiser study: an embedded campaign (CMA-ES with its noise treatment; the default,
# frontier, unless --preset NAME) against random search at exactly the same episode budget, over
# several master seeds, both scored on ONE fixed held-out set of that campaign's distribution that
# no search saw (`quadcpg evaluate --campaign ... --seed HELDOUT_SEED`). Writes OUT/study.md (the
# book's docs/src/results/optimizer-study-PRESET.md), OUT/summary.md (its three summary lines, which
# the README quotes: `python3 scripts/splice.py study-frontier OUT/summary.md`), OUT/study.json
# and each seed's run directory. A finished seed in OUT is reused.
#
#   scripts/optimizer-study.sh [--preset NAME] [OUT_DIR] [SEEDS]
#   e.g. scripts/optimizer-study.sh --preset frontier study-frontier "1 2 3 4 5 6 7 8"
#
# Environment: QUADCPG (the binary; default target/release/quadcpg, built if missing),
# EPISODES (held-out episodes, default 2000), HELDOUT_SEED (default 1000), BACKEND (default cpu),
# BUDGET (search episodes per method, default the default campaign's; a smaller one for a smoke run),
# EXTRA_SED (a sed script applied to the default campaign, for a variant: e.g.
# EXTRA_SED='s/^adaptive = true/adaptive = false/' measures CMA-ES without its noise treatment).
# About 6 minutes per seed (frontier) or 2 (paper) on a 2-core machine. Needs python3 (standard
# library only).
set -euo pipefail
PRESET=frontier
if [ "${1:-}" = "--preset" ]; then
    PRESET=${2:?--preset needs a NAME (quadcpg optimize --list-presets)}
    shift 2
fi
OUT=$(realpath -m "${1:-study}")
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
cd "$(dirname "$0")/.."
SEEDS=${2:-"1 2 3 4 5 6 7 8"}
EPISODES=${EPISODES:-2000}
HELDOUT_SEED=${HELDOUT_SEED:-1000}
BACKEND=${BACKEND:-cpu}
BUDGET=${BUDGET:-}
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
mkdir -p "$OUT"
"$Q" optimize --preset "$PRESET" --print-default > "$OUT/default.toml"
# The study scores on its own held-out set: the campaign's envelope is left out.
python3 - "$OUT/default.toml" <<'EOF'
import sys
p = sys.argv[1]
lines, skip = [], False
for line in open(p):
    if line.startswith("["):
        skip = line.strip() == "[report.envelope]"
    if not skip:
        lines.append(line)
open(p, "w").write("".join(lines))
EOF
if [ -n "$BUDGET" ]; then
    sed -i "s/^episodes = .*/episodes = $BUDGET/" "$OUT/default.toml"
fi
if [ -n "${EXTRA_SED:-}" ]; then
    sed -i "$EXTRA_SED" "$OUT/default.toml"
fi
: > "$OUT/table1.toml"   # an empty gain table: every gain at its Table 1 value
if [ ! -s "$OUT/table1.json" ]; then
    "$Q" evaluate --gains "$OUT/table1.toml" --campaign "$OUT/default.toml" --episodes "$EPISODES" \
        --seed "$HELDOUT_SEED" --no-table1 --backend "$BACKEND" --json > "$OUT/table1.json"
fi
for s in $SEEDS; do
    dir="$OUT/seed-$s"
    if [ -s "$dir/random.json" ]; then
        echo "seed $s: done already" >&2
        continue
    fi
    rm -rf "$dir"
    # The default campaign with this master seed and random search on; its own test stage off
    # (every table is scored on the shared held-out set below instead).
    sed -e "s/^seed = .*/seed = $s/" \
        -e "s/^random_search = .*/random_search = true/" \
        -e "s/^test_episodes = .*/test_episodes = 0/" \
        "$OUT/default.toml" > "$OUT/campaign-$s.toml"
    start=$(date +%s)
    "$Q" optimize "$OUT/campaign-$s.toml" --out "$dir" --backend "$BACKEND" --json > "$OUT/optimize-$s.json"
    echo "seed $s: campaign in $(( $(date +%s) - start )) s" >&2
    python3 - "$dir" <<'EOF'
import json, sys
d = sys.argv[1]
s = json.load(open(f"{d}/checkpoint.json"))["state"]
c = s["candidates"][s["random_best"]]
with open(f"{d}/random.toml", "w") as f:
    f.write(f"# random search's choice ({c['label']}) of {d}\n")
    for name, v in c["gains"]:
        f.write(f"{name} = {v!r}\n")
EOF
    for m in tuned random; do
        g="$dir/best.toml"
        [ "$m" = random ] && g="$dir/random.toml"
        "$Q" evaluate --gains "$g" --campaign "$OUT/default.toml" --episodes "$EPISODES" \
            --seed "$HELDOUT_SEED" --no-table1 --backend "$BACKEND" --json > "$dir/$m.tmp"
        mv "$dir/$m.tmp" "$dir/$m.json"
    done
done
. scripts/stamp.sh
env_note="${BUDGET:+BUDGET=$BUDGET }${EXTRA_SED:+EXTRA_SED='$EXTRA_SED' }"
python3 - "$OUT" "$SEEDS" "$PRESET" "$rev" "$machine" "$env_note" <<'EOF'
import json, math, statistics, sys
out, seeds, preset = sys.argv[1], sys.argv[2].split(), sys.argv[3]
rev, machine, env_note = sys.argv[4], sys.argv[5], sys.argv[6]
t1 = json.load(open(f"{out}/table1.json"))
def spent(st, stage):
    """A stage's episodes: under `solvers` (checkpoint version 3), or flat (version 2)."""
    solver = st.get("solvers", {}).get(stage, st)
    return solver.get(f"{stage}_episodes", 0)
rows = []
for s in seeds:
    d = f"{out}/seed-{s}"
    tu, ra = json.load(open(f"{d}/tuned.json")), json.load(open(f"{d}/random.json"))
    st = json.load(open(f"{d}/checkpoint.json"))["state"]
    rows.append(dict(seed=int(s), tuned=tu["success_rate"], tuned_ci=tu["ci95"],
                     random=ra["success_rate"], random_ci=ra["ci95"],
                     search_episodes=spent(st, "cma") + spent(st, "refine"),
                     random_episodes=spent(st, "random"),
                     tuned_families={f["family"]: f["success_rate"] for f in tu["families"]},
                     random_families={f["family"]: f["success_rate"] for f in ra["families"]}))
n = len(rows)
diff = [r["tuned"] - r["random"] for r in rows]
mean_d = statistics.mean(diff)
# Student t quantiles (two-sided 95%) for n - 1 degrees of freedom.
T = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262,
     10: 2.228, 11: 2.201, 12: 2.179, 15: 2.131, 20: 2.086, 30: 2.042}
if n > 1:
    df = n - 1
    t = T.get(df) or T[min(T, key=lambda k: abs(k - df))]
    half = t * statistics.stdev(diff) / math.sqrt(n)
else:
    half = float("nan")
tuned_mean = statistics.mean(r["tuned"] for r in rows)
random_mean = statistics.mean(r["random"] for r in rows)
worst_tuned = min(r["tuned"] for r in rows)
median_random = statistics.median(r["random"] for r in rows)
pct = lambda x: f"{100 * x:.1f}%"
lines = [
    f"<!-- written by {env_note}scripts/optimizer-study.sh --preset {preset}; commit {rev}; {machine} -->",
    f"# Optimiser study: CMA-ES (the {preset} preset) vs random search",
    "",
    f"Generated by `scripts/optimizer-study.sh --preset {preset}` ({n} master seeds). Each seed runs",
    f"the embedded {preset} campaign with random search on at exactly the same episode budget; both methods' chosen tables",
    f"are scored on one fixed held-out set of {t1['episodes']} episodes (`quadcpg evaluate --seed "
    f"{t1['seed']}`, scenario set {t1['scenario_hash']}), which no search saw. Success = crossed the",
    "goal line and still standing 2 s later.",
    "",
    "| seed | search episodes (each method) | CMA-ES | Wilson 95% | random search | Wilson 95% | difference |",
    "|---|---|---|---|---|---|---|",
]
for r in rows:
    lines.append(f"| {r['seed']} | {r['search_episodes']} / {r['random_episodes']} | {pct(r['tuned'])} | "
                 f"[{r['tuned_ci'][0]:.3f}, {r['tuned_ci'][1]:.3f}] | {pct(r['random'])} | "
                 f"[{r['random_ci'][0]:.3f}, {r['random_ci'][1]:.3f}] | {100 * (r['tuned'] - r['random']):+.1f} |")
lines += [
    "",
    f"- Mean held-out success: CMA-ES {pct(tuned_mean)}, random search {pct(random_mean)}; Table 1 "
    f"{pct(t1['success_rate'])} [{t1['ci95'][0]:.3f}, {t1['ci95'][1]:.3f}] on the same set.",
    f"- Paired difference (CMA-ES - random search): mean {100 * mean_d:+.1f} points, 95% t-interval "
    f"[{100 * (mean_d - half):+.1f}, {100 * (mean_d + half):+.1f}] over {n} seeds.",
    f"- CMA-ES's worst seed {pct(worst_tuned)} against random search's median {pct(median_random)}.",
    "",
    "Per terrain family (mean over seeds; Table 1 on the same set):",
    "",
    "| family | CMA-ES | random search | Table 1 |",
    "|---|---|---|---|",
]
for f in t1["families"]:
    k = f["family"]
    lines.append(f"| {k} | {pct(statistics.mean(r['tuned_families'][k] for r in rows))} | "
                 f"{pct(statistics.mean(r['random_families'][k] for r in rows))} | {pct(f['success_rate'])} |")
open(f"{out}/study.md", "w").write("\n".join(lines) + "\n")
# The three lines the README quotes (scripts/splice.py study-PRESET OUT/summary.md).
open(f"{out}/summary.md", "w").write("\n".join(
    [f"<!-- {env_note}scripts/optimizer-study.sh --preset {preset}; commit {rev}; {machine} -->"]
    + [l for l in lines if l.startswith("- ")]) + "\n")
json.dump(dict(rows=rows, mean_difference=mean_d, ci95=[mean_d - half, mean_d + half],
               tuned_mean=tuned_mean, random_mean=random_mean, table1=t1["success_rate"],
               worst_tuned=worst_tuned, median_random=median_random),
          open(f"{out}/study.json", "w"), indent=1)
print("\n".join(lines))
EOF
