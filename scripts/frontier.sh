#!/usr/bin/env bash
# The frontier table and its figures: runs `quadcpg optimize --preset frontier-long` (PRESET to
# change it), copies the tuned table to docs/frontier-best.toml (its provenance in the comments),
# and writes docs/src/results/frontier.md: the campaign's held-out test, the envelope's edges (the tuned table
# against Table 1, from the campaign's report), and the paper's terrains at 256 starts each, scored
# as the campaign scores (a knee resting on the ground is a fall: --knee-falls) and as the paper's
# figures are (without it).
#
#   scripts/frontier.sh [RUN_DIR]        (default frontier-run; a finished RUN_DIR is reused)
#
# Environment: QUADCPG (the binary; default target/release/quadcpg, built if missing), PRESET
# (default frontier-long). About 15 minutes on a 2-core machine. Needs python3 (standard library).
set -euo pipefail
RUN=$(realpath -m "${1:-frontier-run}")
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
cd "$(dirname "$0")/.."
PRESET=${PRESET:-frontier-long}
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
if [ ! -s "$RUN/best.toml" ]; then
    rm -rf "$RUN"
    start=$(date +%s)
    "$Q" optimize --preset "$PRESET" --out "$RUN" --backend cpu
    echo $(( $(date +%s) - start )) > "$RUN/wall_s"
fi
{
    echo "# The frontier table: which gains to use for rough ground, high steps, drops and pushes."
    echo "# Written by scripts/frontier.sh from \`quadcpg optimize --preset $PRESET\` (docs/src/results/frontier.md has its figures)."
    cat "$RUN/best.toml"
} > docs/frontier-best.toml
paper="flat slope:12 slope:-12 step:0.03 bumps:0.03 course"
mkdir -p "$RUN/paper"
for t in $paper; do
    for g in table1 frontier; do
        for k in knee free; do
            f="$RUN/paper/$g-$k-${t//:/_}.json"
            [ -s "$f" ] && continue
            args=(simulate --terrain "$t" --batch 256 --seed 101 --duration 20 --backend cpu --json)
            [ "$g" = frontier ] && args+=(--gains docs/frontier-best.toml)
            [ "$k" = free ] && args+=(--knees-allowed)
            "$Q" "${args[@]}" > "$f.tmp"
            mv "$f.tmp" "$f"
        done
    done
done
python3 - "$RUN" "$PRESET" "$paper" "$(git rev-parse --short HEAD)" "$(uname -m) $(nproc) cores" <<'EOF'
import json, re, sys
run, preset, paper, rev, machine = sys.argv[1], sys.argv[2], sys.argv[3].split(), sys.argv[4], sys.argv[5]
cp = json.load(open(f"{run}/checkpoint.json"))["state"]
report = open(f"{run}/report.md").read()
wall = open(f"{run}/wall_s").read().strip() if __import__("os").path.exists(f"{run}/wall_s") else "?"
def section(title):
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", report, re.S | re.M)
    return m.group(1).strip() if m else "(missing)"
lines = [
    "# The frontier table",
    "",
    f"<!-- written by scripts/frontier.sh: `quadcpg optimize --preset {preset}` at {rev}, {machine}; "
    f"campaign wall time {wall} s -->",
    "",
    f"`docs/frontier-best.toml` is the tuned table of `quadcpg optimize --preset {preset}` "
    f"({cp['campaign']['budget']['episodes']} search episodes, campaign wall time {wall} s here). "
    "Success, as the campaign scores it: crossed the goal line and still standing 2 s later, "
    "without the trunk touching and without a knee resting on the ground for more than 0.1 s "
    "(`scenarios.knee_is_fall`).",
    "",
    "## Held-out test",
    "",
    section("Held-out test"),
    "",
    "## Envelope",
    "",
    section("Envelope: how far each table reaches"),
    "",
    "## The paper's terrains, 256 starts each (seed 101)",
    "",
    "| terrain | Table 1 | frontier | Table 1, knees free | frontier, knees free |",
    "| --- | --- | --- | --- | --- |",
]
for t in paper:
    cells = []
    for g, k in [("table1", "knee"), ("frontier", "knee"), ("table1", "free"), ("frontier", "free")]:
        s = json.load(open(f"{run}/paper/{g}-{k}-{t.replace(':', '_')}.json"))["summary"]
        cells.append(f"{100 * s['success_rate']:.1f}%")
    lines.append(f"| {t} | " + " | ".join(cells) + " |")
lines.append("")
open("docs/src/results/frontier.md", "w").write("\n".join(lines).replace("](envelope.svg)", "](frontier-envelope.svg)") + "\n")
EOF
cp "$RUN/envelope.svg" docs/src/results/frontier-envelope.svg
echo "wrote docs/frontier-best.toml, docs/src/results/frontier.md and docs/src/results/frontier-envelope.svg" >&2
