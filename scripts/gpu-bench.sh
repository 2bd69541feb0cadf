#!/usr/bin/env bash
# GPU throughput of the step kernel, in one go on a machine with a GPU: a release build, then
# `quadcpg bench --backend gpu --steps 2000 --json` at each batch size, and a Markdown table on
# stdout (batch, wall time, instance-steps per second, adapter).
#
#   scripts/gpu-bench.sh                    # batches 4096 16384 65536 262144
#   BATCHES="1024 4096" STEPS=500 scripts/gpu-bench.sh
#   QUADCPG=target/release/quadcpg scripts/gpu-bench.sh   # skip the build, use this binary
#
# Needs only the Rust toolchain (and a Vulkan, Metal or DX12 driver); parses the JSON with sed,
# so no jq or python. Exits non-zero if the build or any run fails.
set -euo pipefail
cd "$(dirname "$0")/.."

BATCHES=${BATCHES:-"4096 16384 65536 262144"}
STEPS=${STEPS:-2000}
TERRAIN=${TERRAIN:-flat}

if [[ -z "${QUADCPG:-}" ]]; then
  cargo build --release -p quadcpg >&2
  QUADCPG="${CARGO_TARGET_DIR:-target}/release/quadcpg"
fi

num() { # num NAME JSON: a top-level number field
  sed -n "s/.*\"$1\": *\([-+0-9.eE]*\).*/\1/p" <<<"$2"
}
str() { # str NAME JSON: a top-level string field (no escaped quotes in it)
  sed -n "s/.*\"$1\": *\"\([^\"]*\)\".*/\1/p" <<<"$2"
}

echo "| batch | steps | wall_s | instance-steps/s | frozen | adapter |"
echo "|------:|------:|-------:|-----------------:|-------:|:--------|"
for b in $BATCHES; do
  json=$("$QUADCPG" bench --backend gpu --batch "$b" --steps "$STEPS" --terrain "$TERRAIN" --json)
  json=$(tr -d '\n' <<<"$json")
  printf '| %s | %s | %.3f | %.3e | %s | %s |\n' \
    "$(num batch "$json")" "$(num steps "$json")" "$(num wall_s "$json")" \
    "$(num instance_steps_per_s "$json")" "$(num frozen "$json")" "$(str adapter "$json")"
done
