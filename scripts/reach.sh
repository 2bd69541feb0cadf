#!/usr/bin/env bash
# Issue 37's reach targets for one gain file, each cell at its target value on 512 starts and on
# two seeds of the starts' spread (`quadcpg simulate --batch 512 --duration 20 --seed S`, a knee
# on the ground a fall): steps 6 cm, bumps 5 cm, slope down 20°, drops 6 cm and pushes of 0.5 m/s
# both ways at ≥ 90%; the paper's terrains (flat, ±12°, the 3 cm step, 3 cm bumps, the course)
# at ≥ 95%. Writes OUT.md (e.g. docs/src/results/reach.md) with the Wilson interval of each cell.
#
#   scripts/reach.sh GAINS.toml OUT.md
#
# Environment: QUADCPG (the binary; default target/release/quadcpg, built if missing), SEEDS
# (default "0 1"), STARTS (default 512). About a minute on a 2-core machine.
set -euo pipefail
GAINS=${1:?usage: scripts/reach.sh GAINS.toml OUT.md}
OUT=$(realpath -m "${2:?usage: scripts/reach.sh GAINS.toml OUT.md}")
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
GAINS=$(realpath --relative-to="$(dirname "$0")/.." "$GAINS")
cd "$(dirname "$0")/.."
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
SEEDS=${SEEDS:-"0 1"}
STARTS=${STARTS:-512}
# cell label | terrain | extra flags | target
CELLS="step 6 cm|step:0.06||0.90
bumps 5 cm|bumps:0.05||0.90
slope down 20°|slope:-20||0.90
drop 6 cm|drop:0.06||0.90
push forward 0.5 m/s|flat|--push 0.5|0.90
push backward 0.5 m/s|flat|--push -0.5|0.90
flat|flat||0.95
slope up 12°|slope:12||0.95
slope down 12°|slope:-12||0.95
step 3 cm|step:0.03||0.95
bumps 3 cm|bumps:0.03||0.95
the course (Fig. 12)|course||0.95"
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT
while IFS='|' read -r label terrain extra target; do
    for s in $SEEDS; do
        # shellcheck disable=SC2086
        "$Q" simulate --gains "$GAINS" --terrain "$terrain" $extra --batch "$STARTS" --duration 20 \
            --seed "$s" --json | python3 -c '
import json, sys
s = json.load(sys.stdin)["summary"]
print(json.dumps(dict(label=sys.argv[1], terrain=sys.argv[2], extra=sys.argv[3], target=float(sys.argv[4]),
                      seed=int(sys.argv[5]), successes=s["successes"], n=s["count"], ci95=s["ci95"])))
' "$label" "$terrain" "$extra" "$target" "$s" >> "$tmp"
    done
done <<< "$CELLS"
. scripts/stamp.sh
python3 - "$tmp" "$OUT" "$GAINS" "$STARTS" "$SEEDS" "$rev" "$machine" <<'EOF'
import json, sys
tmp, out, gains, starts, seeds, rev, machine = sys.argv[1:8]
rows = [json.loads(l) for l in open(tmp)]
cells = []
for r in rows:
    if not cells or cells[-1][0]["label"] != r["label"]:
        cells.append([])
    cells[-1].append(r)
lines = [
    f"<!-- written by scripts/reach.sh {gains} {out.split('/')[-1]}; commit {rev}; {machine} -->",
    f"# Reach of `{gains}` at the targets",
    "",
    "Each cell at its target value, on each seed of the starts' spread (their CPG phase and start",
    f"x), a knee on the ground a fall: `quadcpg simulate --gains {gains} --terrain step:0.06 --batch {starts} --duration 20 --seed {seeds.split()[0]}`",
    "for the 6 cm step, and so on. The target holds where the success rate is at least the target",
    "on every seed.",
    "",
    "| cell | target | " + " | ".join(f"seed {r['seed']}" for r in cells[0]) + " | holds |",
    "|---|---|" + "---|" * len(cells[0]) + "---|",
]
for c in cells:
    holds = all(r["successes"] >= r["target"] * r["n"] for r in c)
    lines.append(f"| {c[0]['label']} | ≥ {100 * c[0]['target']:.0f}% | " + " | ".join(
        f"{100 * r['successes'] / r['n']:.1f}% ({r['successes']}/{r['n']}) [{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}]"
        for r in c) + f" | {'yes' if holds else '**no**'} |")
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
