#!/usr/bin/env bash
# Which signal moved which gain, and when: one start of a scheduled gain table on one terrain
# (`quadcpg simulate --gains GAINS --terrain TERRAIN --duration 8 --plot DIR`, instance 0), its
# sensed signals and scheduled gains averaged over the first second (flat ground before the
# feature) and over T0–T1 s (on the feature), beside the table's own value. Writes OUT.md and the
# run's figure (signals and scheduled gains over time) as FIG.svg.
#
#   scripts/mechanism.sh GAINS TERRAIN T0 T1 OUT.md FIG.svg
#   e.g. scripts/mechanism.sh docs/preview-round2.toml slope:-20 2.7 3.8 \
#        docs/src/results/mechanism-slope-down.md docs/src/figures/round2-slope-down-signals.svg
#
# Environment: QUADCPG (the binary; default target/release/quadcpg, built if missing). Seconds.
set -euo pipefail
usage="usage: scripts/mechanism.sh GAINS TERRAIN T0 T1 OUT.md FIG.svg"
GAINS=${1:?$usage}
TERRAIN=${2:?$usage}
T0=${3:?$usage}
T1=${4:?$usage}
OUT=$(realpath -m "${5:?$usage}")
FIG=$(realpath -m "${6:?$usage}")
[ -n "${QUADCPG:-}" ] && QUADCPG=$(realpath "$QUADCPG")
GAINS=$(realpath --relative-to="$(dirname "$0")/.." "$GAINS")
cd "$(dirname "$0")/.."
Q=${QUADCPG:-target/release/quadcpg}
if [ ! -x "$Q" ]; then
    cargo build --release -p quadcpg
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$Q" simulate --gains "$GAINS" --terrain "$TERRAIN" --duration 8 --backend cpu --plot "$tmp" --json \
    > "$tmp/summary.json"
cp "$tmp/signals.svg" "$FIG"
. scripts/stamp.sh
python3 - "$tmp" "$OUT" "$FIG" "$GAINS" "$TERRAIN" "$T0" "$T1" "$rev" "$machine" <<'EOF'
import csv, os, sys
tmp, out, fig, gains, terrain, t0, t1, rev, machine = sys.argv[1:10]
t0, t1 = float(t0), float(t1)
rows = list(csv.DictReader(open(f"{tmp}/signals.csv")))
cols = [c for c in rows[0] if c != "time"]
before = [r for r in rows if float(r["time"]) < 1.0]
on = [r for r in rows if t0 <= float(r["time"]) <= t1]
if not on:
    sys.exit(f"no samples in {t0}-{t1} s")
mean = lambda rs, c: sum(float(r[c]) for r in rs) / len(rs)
import json
e = json.load(open(f"{tmp}/summary.json"))["instances"][0]
summary = (f"crossed at {e['t_cross_s']:.2f} s, {e['speed_mps']:.2f} m/s" if e["success"]
           else f"fell at {e['t_fall_s']:.2f} s" if e["fell"] else "did not cross")
rel = os.path.relpath(fig, os.path.dirname(out))
lines = [
    f"<!-- written by scripts/mechanism.sh {gains} {terrain} {t0:g} {t1:g}; commit {rev}; {machine} -->",
    f"# Which signal moved which gain: `{gains}` on `{terrain}`",
    "",
    f"One start (`quadcpg simulate --gains {gains} --terrain {terrain} --duration 8 --plot DIR`, instance 0;",
    f"{summary}). The sensed signals and the gains as the controller ran them, averaged over the first",
    f"second (flat ground, before the feature) and over {t0:g}–{t1:g} s (at the feature); the table's own value",
    "is the gain with every signal at zero.",
    "",
    "| signal or gain | table | 0–1 s | " + f"{t0:g}–{t1:g} s |",
    "|---|---|---|---|",
]
for c in cols:
    first = float(rows[0][c])
    table = "" if c.startswith("sensed_") else f"{first:.4g}"
    name = c.replace("sensed_", "signal ").replace("gain_", "gain ")
    lines.append(f"| {name} | {table} | {mean(before, c):.4g} | {mean(on, c):.4g} |")
lines += ["", f"![signals and scheduled gains on {terrain}]({rel})"]
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
