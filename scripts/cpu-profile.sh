#!/usr/bin/env bash
# Where the CPU lane step spends its time: `perf record` of `quadcpg bench --backend cpu` on one
# thread, each sample attributed through its inlined call chain to a stage of the step
# (scripts/cpu_profile.py). Needs `perf` (Debian: linux-perf) and binutils' addr2line.
#
#   scripts/cpu-profile.sh                       # flat ground, the path `auto` picks
#   SIMD=avx2 TERRAIN=random:7:0.6 scripts/cpu-profile.sh
set -euo pipefail
cd "$(dirname "$0")/.."
SIMD=${SIMD:-auto}
TERRAIN=${TERRAIN:-flat}
BATCH=${BATCH:-2048}
STEPS=${STEPS:-3000}
cargo build --release -q -p quadcpg
BIN=target/release/quadcpg
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
perf record -q -F 2000 -o "$OUT/perf.data" "$BIN" bench --backend cpu --threads 1 \
  --batch "$BATCH" --steps "$STEPS" --simd "$SIMD" --terrain "$TERRAIN" >"$OUT/bench.txt" 2>/dev/null
echo "\`scripts/cpu-profile.sh\` (SIMD=$SIMD TERRAIN=$TERRAIN BATCH=$BATCH STEPS=$STEPS, 1 thread):"
head -1 "$OUT/bench.txt"
python3 scripts/cpu_profile.py "$OUT/perf.data" "$BIN"
