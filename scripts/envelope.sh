#!/usr/bin/env bash
# The robustness envelope of Table 1 and the default campaign's tuned table
# (docs/default-campaign-best.toml): docs/src/results/envelope.md (edges, and each point's success, fell and
# stalled rates), docs/src/results/envelope.svg and docs/src/results/envelope.csv, 128 starts per point (seed 0), 8 points
# per family, 20 s episodes. About 70 s on 2 cores with a release build.
# Usage: scripts/envelope.sh [path/to/quadcpg]
#   GAINS=reach=docs/reach-best.toml NAME=reach-envelope scripts/envelope.sh
#     another table beside Table 1 (LABEL=FILE), into docs/src/results/NAME.{md,svg,csv}; only
#     the default NAME (envelope) is spliced into the pages that quote its edges.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/quadcpg}
GAINS=${GAINS:-tuned=docs/default-campaign-best.toml}
NAME=${NAME:-envelope}
R=docs/src/results/$NAME
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
[ -x "$bin" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 1; }
cmd=(experiment envelope --gains "$GAINS" --starts 128 --points 8
     --duration 20 --seed 0 --backend cpu --svg "$R.svg" --csv "$R.csv" --json)
"$bin" "${cmd[@]}" > /tmp/quadcpg-envelope.json
. scripts/stamp.sh
CMD="quadcpg ${cmd[*]}" REV="$rev" MACHINE="$machine" NAME="$NAME" GAINS="$GAINS" python3 - > "$R.md" <<'PY'
import json, os, sys
v = json.load(open("/tmp/quadcpg-envelope.json"))
print(f"<!-- written by scripts/envelope.sh: {os.environ['CMD']}; commit {os.environ['REV']}; "
      f"{os.environ['MACHINE']}; {v['adapter']}; {v['wall_s']:.0f} s -->")
print("# The robustness envelope" + ("" if os.environ["NAME"] == "envelope" else
      f" of `{os.environ['GAINS'].split('=', 1)[-1]}`") + "\n")
print(f"Success (crossed, and still standing 2 s later; the trunk touching the ground, or a knee "
      f"resting on it for more than 0.1 s, is a fall) of {v['starts']} starts per point, "
      f"{v['duration_s']:.0f} s episodes, seed {v['seed']}, all reflexes; {v['episodes']} episodes. "
      "An edge is the severity at which the success rate falls below 90% (50%), interpolated "
      "between the grid's points; [its interval] is where the curves of the points' Wilson 95% "
      "bounds cross, and (a–b) the grid points around it, the edge's resolution. "
      "Where a curve still holds 50% at the end of its family's grid, the grid is widened "
      "(its span doubled, at its spacing) until every curve falls below 50% or the family's "
      "limit is reached; `≥ x (limit)`: the curve holds at that limit (the most the inputs "
      "take: 15 cm steps and drops, 30°, 10 cm bumps and rough ground, 3 m/s, μ 0.01, +200%), "
      "beyond the range.\n")
print(f"![envelope]({os.environ['NAME']}.svg)\n")
print("## Edges\n")
sys.path.insert(0, "scripts")
from envelope_edges import print_edges, tables_and_families
tables, fams = tables_and_families(v)
by = {(c["table"], c["family"]): c for c in v["curves"]}
print_edges(v)
print("\n## Every point: success / fell / stalled, %\n")
for f in fams:
    # A widened grid only appends points, so the longest curve's are every curve's.
    pts = max((by[(t, f)]["points"] for t in tables), key=len)
    print(f"### {f} ({by[(tables[0], f)]['unit']})\n")
    print("| table | " + " | ".join(f"{p['value']:.3g}" for p in pts) + " |")
    print("|---|" + "---|" * len(pts))
    for t in tables:
        have = {p["value"]: p for p in by[(t, f)]["points"]}
        row = [f"{100*have[p['value']]['success_rate']:.0f} / {100*have[p['value']]['fell_rate']:.0f} / "
               f"{100*have[p['value']]['stalled_rate']:.0f}" if p["value"] in have else "-"
               for p in pts]
        print(f"| {t} | " + " | ".join(row) + " |")
    print()
PY
# The table of edges, wherever the README or the book quotes it (between its markers).
if [ "$NAME" != envelope ]; then
  echo "wrote $R.md, $R.svg, $R.csv"
  exit 0
fi
python3 - > "$tmp/edges.md" <<'PY'
md = open("docs/src/results/envelope.md").read()
print(md.splitlines()[0] + "\n\n" + md.split("## Edges\n\n", 1)[1].split("\n\n", 1)[0])
PY
python3 scripts/splice.py envelope "$tmp/edges.md"
echo "wrote docs/src/results/envelope.md, docs/src/results/envelope.svg, docs/src/results/envelope.csv"
