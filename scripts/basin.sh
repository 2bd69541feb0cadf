#!/usr/bin/env bash
# The basin of walking: `quadcpg experiment sensitivity` on the default model (every unstated value
# alone over ±30%, then all at once in a Latin hypercube), written to docs/src/results/basin.md
# (its summary, with the command, commit and machine), docs/src/figures/sensitivity.svg (the
# tornado chart), and spliced between the `basin` markers of "Reproducing the paper".
# About 30 s on 2 cores with a release build.
# Usage: scripts/basin.sh [path/to/quadcpg]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/quadcpg}
[ -x "$bin" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
. scripts/stamp.sh
"$bin" experiment sensitivity --backend cpu --out "$tmp/out" > /dev/null
stamp="<!-- written by scripts/basin.sh: quadcpg experiment sensitivity --backend cpu; commit $rev; $machine -->"
{ echo "$stamp"; cat "$tmp/out/summary.md"; } > docs/src/results/basin.md
# In the chapter, without the summary's own title.
{ echo "$stamp"; grep -v '^# ' "$tmp/out/summary.md"; } > "$tmp/basin.md"
cp "$tmp/out/sensitivity.svg" docs/src/figures/sensitivity.svg
python3 scripts/splice.py basin "$tmp/basin.md"
echo "wrote docs/src/results/basin.md and docs/src/figures/sensitivity.svg"
