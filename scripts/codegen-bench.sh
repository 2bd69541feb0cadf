#!/usr/bin/env bash
# What the compiler alone could give the lane step: this tree's release build beside two builds of
# the same source with other code generation, timed interleaved in one sitting (2 threads, flat
# and random terrain), and whether each keeps the lanes bitwise equal to the scalar path:
#   fma  LLVM's FMA contraction (`-C llvm-args=-fp-contract=fast`): a multiply and an add in one
#        rounding wherever the AVX2/AVX-512 lanes allow it (changes rounding);
#   fat  whole-program LTO in one codegen unit (`lto = "fat"`, `codegen-units = 1`; exact).
#
#   scripts/codegen-bench.sh          # builds the three (about 20 min on 2 cores), REPS=5 runs
#                                     # each; the table on stdout and in
#                                     # docs/src/results/codegen-bench.md
#   HEAD_BIN=... FMA_BIN=... FAT_BIN=... scripts/codegen-bench.sh   # time builds made before
set -euo pipefail
cd "$(dirname "$0")/.."
REPS=${REPS:-5}
BATCH=${BATCH:-4096}
STEPS=${STEPS:-2000}
WORK=${WORK:-/tmp/codegen-bench}
. scripts/stamp.sh
mkdir -p "$WORK"
build() { # build NAME [ENV...]: a release build of this tree into $WORK/NAME, printing the binary
  local name=$1
  shift
  env CARGO_TARGET_DIR="$WORK/$name" "$@" cargo build --release -q -p quadcpg >&2
  echo "$WORK/$name/release/quadcpg"
}
# The tree's own flags (.cargo/config.toml) must stay in a RUSTFLAGS that replaces them.
FLAGS=$(python3 -c 'import tomllib; print(" ".join(tomllib.load(open(".cargo/config.toml", "rb"))["build"]["rustflags"]))')
HEAD_BIN=${HEAD_BIN:-$(build head)}
FMA_BIN=${FMA_BIN:-$(build fma RUSTFLAGS="$FLAGS -C llvm-args=-fp-contract=fast")}
FAT_BIN=${FAT_BIN:-$(build fat CARGO_PROFILE_RELEASE_LTO=fat CARGO_PROFILE_RELEASE_CODEGEN_UNITS=1)}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

for name in head fma fat; do
  bin_var="${name^^}_BIN"
  bin=${!bin_var}
  objdump -d --no-show-raw-insn "$bin" | grep -cE 'vfn?m(add|sub)[0-9]+[ps]s' >"$OUT/fma-count-$name" || true
  "$bin" bench --backend cpu --batch 1024 --steps 500 --threads 2 --terrain random:7:0.6 --compare --json \
    >"$OUT/compare-$name.json"
done
for rep in $(seq "$REPS"); do
  for terrain in flat random:7:0.6; do
    for name in head fma fat; do
      bin_var="${name^^}_BIN"
      "${!bin_var}" bench --backend cpu --batch "$BATCH" --steps "$STEPS" --threads 2 \
        --terrain "$terrain" --json >"$OUT/run-$name-${terrain%%:*}-$rep.json"
    done
  done
done

REV=$rev MACHINE=$machine REPS=$REPS BATCH=$BATCH STEPS=$STEPS python3 - "$OUT" <<'EOF' | tee docs/src/results/codegen-bench.md
import glob, json, os, statistics, sys
out = sys.argv[1]
env = os.environ
def rates(name, terrain):
    return [json.load(open(p))["instance_steps_per_s"] / 1e6
            for p in sorted(glob.glob(f"{out}/run-{name}-{terrain}-*.json"))]
print(f"<!-- written by scripts/codegen-bench.sh; commit {env['REV']} -->")
print("# What code generation alone gives the lane step\n")
print(f"`scripts/codegen-bench.sh` (REPS={env['REPS']}), {env['MACHINE']}: this tree's release build "
      f"beside the same source built with FMA contraction and with whole-program LTO, "
      f"{env['REPS']} interleaved runs each, one sitting, 2 threads, batch {env['BATCH']} × "
      f"{env['STEPS']} steps, `--simd auto` (M instance-steps/s; the ratio is of the medians).\n")
print("| build | code generation | FMA instructions | lanes = scalar | flat | random | flat / release | random / release |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
what = {"head": "the release profile", "fma": "`-C llvm-args=-fp-contract=fast`",
        "fat": "`lto = \"fat\"`, `codegen-units = 1`"}
med = {t: statistics.median(rates("head", t)) for t in ("flat", "random")}
for name in ("head", "fma", "fat"):
    c = json.load(open(f"{out}/compare-{name}.json"))["compare"]
    n = open(f"{out}/fma-count-{name}").read().strip()
    cells = []
    for t in ("flat", "random"):
        xs = rates(name, t)
        cells.append(f"{min(xs):.2f}–{max(xs):.2f} (median {statistics.median(xs):.2f})")
    ratios = [f"{statistics.median(rates(name, t)) / med[t]:.3f}" for t in ("flat", "random")]
    print(f"| {name} | {what[name]} | {n} | {'yes' if c['identical'] else 'no'} | "
          f"{cells[0]} | {cells[1]} | {ratios[0]} | {ratios[1]} |")
EOF
