#!/usr/bin/env bash
# Ships docs/reach-best.toml, the one file that holds every reach target: runs the
# frontier-preview-face preset (the default campaign's table searched again with the preview's
# face, engine::senses) on master seeds SEEDS, scores each run on the study's held-out set (seed
# 1000) and a second set (seed 2000), and runs the reach targets (scripts/reach.sh, seeds 0 and 1
# of the starts) on each. The table shipped is the run that holds the most targets (ties: the
# higher score on the second set); its reach is then measured again on starts no choice used
# (seeds 2 and 3). Writes docs/reach-best.toml (the run's best.toml under a header) and
# docs/src/results/reach-best.md.
#
#   scripts/ship-face.sh OUT
#
# Environment: QUADCPG (default target/release/quadcpg, built if missing), SEEDS (default
# "1 2"), EPISODES (default 2000). About 12 minutes on a 2-core machine.
set -euo pipefail
mkdir -p "${1:?usage: scripts/ship-face.sh OUT}"
OUT=$(realpath "$1")
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
cd "$(dirname "$0")/.."
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
SEEDS=${SEEDS:-"1 2"}
EPISODES=${EPISODES:-2000}
"$Q" optimize --print-default --preset frontier > "$OUT/frontier.toml"
for s in $SEEDS; do
    run=$OUT/seed-$s
    if [ ! -s "$run/best.toml" ]; then
        "$Q" optimize --print-default --preset frontier-preview-face | sed "s/^seed = .*/seed = $s/" \
            > "$OUT/campaign-$s.toml"
        rm -rf "$run"
        "$Q" optimize "$OUT/campaign-$s.toml" --out "$run" --backend cpu --json > "$OUT/optimize-$s.json"
    fi
    for set in 1000 2000; do
        [ -s "$run/set-$set.json" ] || "$Q" evaluate --gains "$run/best.toml" --campaign "$OUT/frontier.toml" \
            --episodes "$EPISODES" --seed "$set" --no-table1 --backend cpu --json > "$run/set-$set.json"
    done
    [ -s "$run/reach.md" ] || QUADCPG=$Q bash scripts/reach.sh "$run/best.toml" "$run/reach.md" > /dev/null
done
pick=$(python3 - "$OUT" $SEEDS <<'EOF'
import json, sys
out, seeds = sys.argv[1], sys.argv[2:]
held = lambda s: open(f"{out}/seed-{s}/reach.md").read().count("| yes |")
second = lambda s: json.load(open(f"{out}/seed-{s}/set-2000.json"))["success_rate"]
print(max(seeds, key=lambda s: (held(s), second(s))))
EOF
)
{
    echo "# The reach table: every reach target of the frontier in one file (a 6 cm step, 5 cm bumps,"
    echo "# 20° down, 6 cm drops, pushes of 0.5 m/s both ways, the paper's terrains), with the preview's face."
    echo "# Written by scripts/ship-face.sh from the frontier-preview-face run of master seed $pick (chosen"
    echo "# on the reach targets); docs/src/results/reach-best.md has its figures."
    cat "$OUT/seed-$pick/best.toml"
} > docs/reach-best.toml
SEEDS="2 3" QUADCPG=$Q bash scripts/reach.sh docs/reach-best.toml "$OUT/fresh-reach.md" > /dev/null
. scripts/stamp.sh
python3 - "$OUT" "$pick" "$rev" "$machine" $SEEDS <<'EOF'
import json, sys
out, pick, rev, machine, seeds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5:]
pct = lambda x: f"{100 * x:.1f}%"
ci = lambda d: f"{pct(d['success_rate'])} [{d['ci95'][0]:.3f}, {d['ci95'][1]:.3f}]"
lines = [
    f"<!-- written by scripts/ship-face.sh; commit {rev}; {machine} -->",
    "# The reach table, `docs/reach-best.toml`",
    "",
    "`quadcpg optimize --preset frontier-preview-face` on each master seed: the default campaign's",
    "table (`docs/preview-round2.toml`) searched again within ±10% of every range, with 5 Δ more on",
    "the preview's face (`preview_face`: the part of the rise ahead that lies in one 0.1 m interval,",
    "as a step's does and a slope's does not). Each run is scored on the study's held-out set",
    "(2000 episodes of the frontier distribution, seed 1000) and a second set (seed 2000), and at the",
    "reach targets (`scripts/reach.sh`, 512 starts on seeds 0 and 1 of their spread). The table",
    "shipped is the run that holds the most targets; its reach is then measured again on seeds 2",
    "and 3, starts that no choice used.",
    "",
    "| master seed | study's set (seed 1000) | second set (seed 2000) | targets held (of 12) | families below 90% on the study's set |",
    "|---|---|---|---|---|",
]
for s in seeds:
    a = json.load(open(f"{out}/seed-{s}/set-1000.json"))
    b = json.load(open(f"{out}/seed-{s}/set-2000.json"))
    held = open(f"{out}/seed-{s}/reach.md").read().count("| yes |")
    low = ", ".join(f"{f['family']} {pct(f['success_rate'])}" for f in a["families"] if f["success_rate"] < 0.9)
    mark = " (shipped)" if s == pick else ""
    lines.append(f"| {s}{mark} | {ci(a)} | {ci(b)} | {held} | {low} |")
lines += ["", "## At the targets", "",
          "Each cell at its target value on 512 starts, a knee on the ground a fall:",
          "`quadcpg simulate --gains docs/reach-best.toml --terrain step:0.06 --batch 512 --duration 20 --seed 2`",
          "for the 6 cm step, and so on (`scripts/reach.sh`). A target holds where every seed's rate is at",
          "least the target."]
for label, path in [("on seeds 0 and 1 (the starts the choice used)", f"{out}/seed-{pick}/reach.md"),
                    ("on seeds 2 and 3 (fresh starts)", f"{out}/fresh-reach.md")]:
    table = [l for l in open(path).read().splitlines() if l.startswith("|")]
    lines += ["", f"### {label[0].upper() + label[1:]}", ""] + table
open("docs/src/results/reach-best.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines[:20]))
EOF
