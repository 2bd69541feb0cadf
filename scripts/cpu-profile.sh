#!/usr/bin/env bash
# Where the CPU lane step spends its time: `perf record` of `quadcpg bench --backend cpu` on one
# thread, each sample attributed through its inlined call chain to a stage of the step
# (scripts/cpu_profile.py). Writes docs/src/results/cpu-profile.md. Needs `perf` (Debian:
# linux-perf) and binutils' addr2line.
#
#   scripts/cpu-profile.sh                       # flat ground, the path `auto` picks
#   SIMD=avx2 TERRAIN=random:7:0.6 scripts/cpu-profile.sh
set -euo pipefail
cd "$(dirname "$0")/.."
SIMD=${SIMD:-auto}
TERRAIN=${TERRAIN:-flat}
BATCH=${BATCH:-2048}
STEPS=${STEPS:-3000}
# BIN: the binary to profile (default: this tree's release build, built first).
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p quadcpg
  BIN=target/release/quadcpg
fi
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
perf record -q -F 2000 -o "$OUT/perf.data" "$BIN" bench --backend cpu --threads 1 \
  --batch "$BATCH" --steps "$STEPS" --simd "$SIMD" --terrain "$TERRAIN" >"$OUT/bench.txt" 2>/dev/null
python3 scripts/cpu_profile.py "$OUT/perf.data" "$BIN" >"$OUT/stages.md"
source scripts/stamp.sh
isa=$(grep -o -m1 -w 'avx512f' /proc/cpuinfo >/dev/null && echo AVX-512 || echo "AVX2, no AVX-512")
{
  echo "<!-- written by scripts/cpu-profile.sh (STEPS=$STEPS); commit $rev -->"
  echo "# Where the CPU lane step spends its time"
  echo
  echo "Written by \`STEPS=$STEPS scripts/cpu-profile.sh\` (SIMD=$SIMD TERRAIN=$TERRAIN BATCH=$BATCH, 1"
  echo "thread), $(date +%F), on $machine ($isa), at commit $rev. Each perf sample is"
  echo "attributed through its inlined call chain to the first stage that matches it (see"
  echo "\`scripts/cpu_profile.py\` for the rules)."
  echo
  echo '```'
  head -1 "$OUT/bench.txt"
  sed -n '1p' "$OUT/stages.md"
  echo '```'
  echo
  sed '1,2d' "$OUT/stages.md"
} >"$OUT/page.md"
cp "$OUT/page.md" docs/src/results/cpu-profile.md
cat docs/src/results/cpu-profile.md
