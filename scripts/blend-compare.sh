#!/usr/bin/env bash
# The schedule's two forms compared (issue 37): a blend of the specialist tables, weighed in by
# gates on the sensed signals (engine::gains::Blend), against the linear schedule. Writes blend
# campaigns from the frontier campaign with scripts/blend.py: the base is the best fixed table
# (docs/frontier-best.toml), gate 0 weighs in the step specialist and gate 1 the bumps
# specialist (docs/specialists/), and only the gates are searched, on the proprioceptive signals
# ("proprio") or on every signal, the preview's too ("preview"), at the frontier campaign's
# budget on master seeds SEEDS. Each tuned table is scored on the study's held-out set (2000
# episodes, seed 1000) beside its base, and the page docs/src/results/blend.md is written.
#
#   scripts/blend-compare.sh OUT
#
# Environment: QUADCPG (default target/release/quadcpg, built if missing), SEEDS (default "1"),
# EPISODES (default 2000). About 8 minutes a seed on a 2-core machine.
set -euo pipefail
mkdir -p "${1:?usage: scripts/blend-compare.sh OUT}"
OUT=$(realpath "$1")
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
cd "$(dirname "$0")/.."
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
SEEDS=${SEEDS:-1}
EPISODES=${EPISODES:-2000}
SPECS="docs/specialists/step-best.toml docs/specialists/bumps-best.toml"
"$Q" optimize --print-default --preset frontier > "$OUT/frontier.toml"
score() {
    [ -s "$2" ] || "$Q" evaluate --gains "$1" --campaign "$OUT/frontier.toml" --episodes "$EPISODES" \
        --seed 1000 --no-table1 --backend cpu --json > "$2"
}
score docs/frontier-best.toml "$OUT/base.json"
for form in proprio preview; do
    signals=pitch,pitch_rate,stumble,load_shift
    [ "$form" = preview ] && signals=$signals,preview_rise,preview_rough,preview_face
    for s in $SEEDS; do
        run=$OUT/$form-$s
        if [ ! -s "$run/best.toml" ]; then
            python3 scripts/blend.py "$OUT/frontier.toml" "frontier-blend-$form" docs/frontier-best.toml \
                $SPECS --signals "$signals" | sed "s/^seed = .*/seed = $s/" > "$OUT/campaign-$form-$s.toml"
            rm -rf "$run"
            "$Q" optimize "$OUT/campaign-$form-$s.toml" --out "$run" --backend cpu --json > "$OUT/optimize-$form-$s.json"
        fi
        score "$run/best.toml" "$run/set-1000.json"
    done
done
. scripts/stamp.sh
python3 - "$OUT" "$rev" "$machine" $SEEDS <<'PY'
import json, sys
out, rev, machine, seeds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
pct = lambda x: f"{100 * x:.1f}%"
ci = lambda d: f"{pct(d['success_rate'])} [{d['ci95'][0]:.3f}, {d['ci95'][1]:.3f}]"
fam = lambda d: {f["family"]: f["success_rate"] for f in d["families"]}
base = json.load(open(f"{out}/base.json"))
rows = [("the base, docs/frontier-best.toml (every gate shut)", base)]
for form in ["proprio", "preview"]:
    for s in seeds:
        rows.append((f"blend, {form} gates, master seed {s}", json.load(open(f"{out}/{form}-{s}/set-1000.json"))))
families = [f["family"] for f in base["families"]]
lines = [
    f"<!-- written by scripts/blend-compare.sh; commit {rev}; {machine} -->",
    "# The blend form against the linear schedule",
    "",
    "The second form of issue 37's gain schedule: the best fixed table (`docs/frontier-best.toml`)",
    "with two specialists weighed in by gates on the sensed signals (`[blend.k]`, `engine::gains`):",
    "gate 0 the step specialist, gate 1 the bumps specialist (`docs/specialists/`). Each gate's",
    "weight is a smooth step of its bias plus its signals' weighted sum; only the gates are searched",
    "(`scripts/blend.py`), on the proprioceptive signals (10 values) or on every signal (16), by",
    "the frontier campaign at its budget (80,000 episodes), starting from every gate shut. Scored on",
    "the study's held-out set (2000 episodes of the frontier distribution, seed 1000), a knee on",
    "the ground a fall.",
    "",
    "| table | held out | " + " | ".join(families) + " |",
    "|---|---|" + "---|" * len(families),
]
for label, d in rows:
    f = fam(d)
    lines.append(f"| {label} | {ci(d)} | " + " | ".join(pct(f[x]) for x in families) + " |")
import tomllib
lines += ["", "## The gates found", "",
          "Each gate's bias and weights (per unit of the signal) in the tuned table: gate 0 weighs in",
          "the step specialist, gate 1 the bumps specialist; a gate is open where the sum passes 1.", ""]
for form in ["proprio", "preview"]:
    for s in seeds:
        t = tomllib.load(open(f"{out}/{form}-{s}/best.toml", "rb"))
        for k, g in sorted(t.get("blend", {}).items()):
            terms = ", ".join(f"{n} {v:+.3g}" for n, v in g.get("gate", {}).items())
            lines.append(f"- {form}, seed {s}, gate {k}: {terms}")
open("docs/src/results/blend.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
