#!/usr/bin/env bash
# The book's pictures (docs/src/figures/), each from the command beside it, with Table 1 and the
# default model unless said otherwise. About 3 minutes on 2 cores with a release build.
# Usage: scripts/figures.sh [path/to/quadcpg]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-target/release/quadcpg}")
[ -x "$bin" ] || { echo "build first: cargo build --release -p quadcpg" >&2; exit 1; }
fig=docs/src/figures
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
# The robot on the paper's Fig. 12 course, animated (the README's picture).
"$bin" simulate --terrain course --duration 18 --backend cpu --animate "$fig/course.svg" > /dev/null
# N_Tr and the vertical force per leg, the gait diagram, the terrain with the trunk's path.
"$bin" simulate --terrain flat --duration 4 --backend cpu --plot "$tmp/plot" > /dev/null
cp "$tmp/plot/ntr_force.svg" "$tmp/plot/gait.svg" "$tmp/plot/terrain.svg" "$fig/"
# (The basin's tornado chart, sensitivity.svg, is scripts/basin.sh's.)
# §3: Fig. 4 (entrainment) and Fig. 6 (the Joule loss over the stable band).
"$bin" experiment entrainment --backend cpu --out "$tmp/s3" > /dev/null
"$bin" experiment cpg-period --backend cpu --out "$tmp/s3" > /dev/null
cp "$tmp/s3/entrainment.svg" "$fig/entrainment.svg"
cp "$tmp/s3/cpg-period-energy.svg" "$fig/cpg-period-energy.svg"
# A paper-preset campaign's convergence.
"$bin" optimize --preset paper --backend cpu --out "$tmp/run" > /dev/null
cp "$tmp/run/objective.svg" "$fig/objective.svg"
echo "wrote $fig: course.svg ntr_force.svg gait.svg terrain.svg entrainment.svg cpg-period-energy.svg objective.svg ($(git rev-parse --short HEAD))"
