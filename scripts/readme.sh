#!/usr/bin/env bash
# The sample outputs that the README and "Getting started" show: runs the README's main command
# (`quadcpg optimize --out run1`, the embedded frontier campaign, a few minutes on 2 cores) and a
# flat-ground `simulate`, and splices an excerpt of each, with the command, commit and machine,
# between the pages' markers (scripts/splice.py). Lines longer than 120 bytes are cut.
# Usage: scripts/readme.sh [path/to/quadcpg]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/quadcpg}
[ -x "$bin" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
. scripts/stamp.sh
cut120() { python3 -c 'import sys
for l in sys.stdin.read().splitlines():
    if len(l.encode()) > 120:
        while len(l.encode()) > 117: l = l[:-1]
        l += "..."
    print(l)'; }

(cd "$tmp" && "$OLDPWD/$bin" optimize --out run1 > out.txt 2> err.txt)
{
    echo "<!-- \`quadcpg optimize --out run1\` (scripts/readme.sh); commit $rev; $machine -->"
    echo '```text'
    { grep -m1 '^quadcpg: optimize: campaign' "$tmp/err.txt"; echo "…"; grep ' cma batch ' "$tmp/err.txt" | awk '{ a[NR] = $0 } END { print a[int(NR / 2) + 1] }'
      echo "…"; cat "$tmp/out.txt"; } | cut120
    echo '```'
} > "$tmp/optimize.md"
python3 scripts/splice.py quickstart-optimize "$tmp/optimize.md"

"$bin" simulate --terrain flat --duration 20 --batch 16 > "$tmp/sim.txt"
{
    echo "<!-- \`quadcpg simulate --terrain flat --duration 20 --batch 16\` (scripts/readme.sh); commit $rev; $machine -->"
    echo '```text'
    { head -3 "$tmp/sim.txt"; echo "    …"; sed -n '16,17p' "$tmp/sim.txt"; tail -n +18 "$tmp/sim.txt"; } | cut120
    echo '```'
} > "$tmp/simulate.md"
python3 scripts/splice.py quickstart-simulate "$tmp/simulate.md"
