#!/usr/bin/env bash
# Ships the proprioceptive schedule's table, docs/adaptive-best.toml, from the study's
# frontier-adaptive runs (scripts/adaptive-study.sh OUT: OUT/frontier-adaptive/seed-N/best.toml).
# The run is chosen on a second held-out set (EPISODES episodes of the frontier distribution, seed
# 2000), not on the study's set (seed 1000) its score is reported on, so the choice does not
# inflate that score. Writes docs/adaptive-best.toml (the run's best.toml under a header) and
# docs/src/results/adaptive-best.md: every run on both sets, the chosen table's envelope (128
# starts per point) and its reach at the targets (scripts/reach.sh).
#
#   scripts/ship-adaptive.sh STUDY_OUT
#
# Environment: QUADCPG (default target/release/quadcpg, built if missing), EPISODES (default
# 2000), STARTS (the envelope's, default 128). About 10 minutes on a 2-core machine.
set -euo pipefail
STUDY=$(realpath "${1:?usage: scripts/ship-adaptive.sh STUDY_OUT}")/frontier-adaptive
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
cd "$(dirname "$0")/.."
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
EPISODES=${EPISODES:-2000}
STARTS=${STARTS:-128}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for run in "$STUDY"/seed-*; do
    s=${run##*seed-}
    [ -s "$run/second.json" ] || "$Q" evaluate --gains "$run/best.toml" --campaign "$STUDY/default.toml" \
        --episodes "$EPISODES" --seed 2000 --no-table1 --backend cpu --json > "$run/second.json"
    echo "$s" >> "$tmp/seeds"
done
pick=$(python3 - "$STUDY" "$tmp/seeds" <<'EOF'
import json, sys
study, seeds = sys.argv[1], open(sys.argv[2]).read().split()
print(max(seeds, key=lambda s: json.load(open(f"{study}/seed-{s}/second.json"))["success_rate"]))
EOF
)
{
    echo "# The proprioceptive table: gains that follow the robot's pitch, stumbles and load shift."
    echo "# Written by scripts/ship-adaptive.sh from the study's frontier-adaptive run of master seed $pick"
    echo "# (chosen on a second held-out set, seed 2000); docs/src/results/adaptive-best.md has its figures."
    cat "$STUDY/seed-$pick/best.toml"
} > docs/adaptive-best.toml
"$Q" experiment envelope --gains adaptive=docs/adaptive-best.toml --starts "$STARTS" --points 8 \
    --duration 20 --seed 0 --backend cpu --json > "$tmp/envelope.json"
bash scripts/reach.sh docs/adaptive-best.toml "$tmp/reach.md" > /dev/null
. scripts/stamp.sh
python3 - "$STUDY" "$tmp/seeds" "$pick" "$tmp" "$STARTS" "$rev" "$machine" <<'EOF'
import json, sys
study, seeds, pick, tmp, starts, rev, machine = sys.argv[1:8]
seeds = open(seeds).read().split()
pct = lambda x: f"{100 * x:.1f}%"
lines = [
    f"<!-- written by scripts/ship-adaptive.sh; commit {rev}; {machine} -->",
    "# The proprioceptive table, `docs/adaptive-best.toml`",
    "",
    "The study's `frontier-adaptive` runs (from Table 1, 80,000 search episodes each: the gains and",
    "12 Δ on pitch, stumbles and load shift), each scored on the study's held-out set (seed 1000)",
    "and on a second set (seed 2000). The table shipped is the best on the second set, so that its",
    "score on the study's set is not chosen on it.",
    "",
    "| master seed | study's set (seed 1000) | second set (seed 2000) |",
    "|---|---|---|",
]
for s in seeds:
    a = json.load(open(f"{study}/seed-{s}/tuned.json"))
    b = json.load(open(f"{study}/seed-{s}/second.json"))
    mark = " (shipped)" if s == pick else ""
    lines.append(f"| {s}{mark} | {pct(a['success_rate'])} [{a['ci95'][0]:.3f}, {a['ci95'][1]:.3f}] | "
                 f"{pct(b['success_rate'])} [{b['ci95'][0]:.3f}, {b['ci95'][1]:.3f}] |")
import contextlib, io
sys.path.insert(0, "scripts")
from envelope_edges import print_edges
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    print_edges(json.load(open(f"{tmp}/envelope.json")))
reach = open(f"{tmp}/reach.md").read().split("\n", 2)[2].strip()
lines += ["", f"## Envelope: 90% and 50% edges, beside Table 1", "",
          f"`quadcpg experiment envelope --gains adaptive=docs/adaptive-best.toml --starts {starts} --points 8 --duration 20 --seed 0`",
          "(an edge as on [the envelope page](envelope.md), a knee on the ground a fall):", "",
          buf.getvalue().strip(), "", "## At the targets", "", reach]
open("docs/src/results/adaptive-best.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines[:20]))
EOF
