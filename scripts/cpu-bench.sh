#!/usr/bin/env bash
# CPU throughput in one sitting: the lane-batched CPU path (`--simd auto`) beside the scalar path
# (`bench --compare`: the same batch, both timed, results checked bitwise equal), on 2 threads and
# on 1; every lane path by name beside `auto` on 2 threads (what `auto` picked, and how close);
# on flat ground and on random terrain; the GPU backend on whatever adapter there is (lavapipe
# here); and MuJoCo's peer model, so that every ratio in the table is measured in the same sitting.
#
#   scripts/cpu-bench.sh            # REPS=3 runs of each: the tables on stdout and in
#                                   # docs/src/results/cpu-bench.md (the performance chapter's)
#   REPS=5 BATCH=4096 STEPS=2000 scripts/cpu-bench.sh
#   MUJOCO_BENCH=/path/to/bench.py scripts/cpu-bench.sh   # the peer script (default: ../shared/peers/mujoco)
#   BASELINE_BIN=/path/to/older/quadcpg scripts/cpu-bench.sh  # also time another build's `bench --backend cpu`
#
# Needs python3; the MuJoCo row needs `pip install mujoco numpy` (skipped without it).
set -euo pipefail
cd "$(dirname "$0")/.."
REPS=${REPS:-3}
BATCH=${BATCH:-4096}
STEPS=${STEPS:-2000}
MUJOCO_BENCH=${MUJOCO_BENCH:-../shared/peers/mujoco/bench.py}
# BIN: the binary to time (default: this tree's release build, built first).
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p quadcpg
  BIN=target/release/quadcpg
fi
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

for rep in $(seq "$REPS"); do
  for threads in 2 1; do
    for terrain in flat random:7:0.6; do
      "$BIN" bench --backend cpu --batch "$BATCH" --steps "$STEPS" --threads "$threads" \
        --terrain "$terrain" --compare --json >"$OUT/cpu-$threads-${terrain%%:*}-$rep.json"
      if [ "$threads" = 2 ]; then
        # Every lane path by name, beside `auto` (the run above), to show what `auto` picked.
        for simd in avx512 avx2 sse2; do
          "$BIN" bench --backend cpu --batch "$BATCH" --steps "$STEPS" --threads 2 \
            --terrain "$terrain" --simd "$simd" --json >"$OUT/path-$simd-${terrain%%:*}-$rep.json" 2>/dev/null \
            || rm -f "$OUT/path-$simd-${terrain%%:*}-$rep.json"
        done
      fi
      if [ -n "${BASELINE_BIN:-}" ]; then
        "$BASELINE_BIN" bench --backend cpu --batch "$BATCH" --steps "$STEPS" --threads "$threads" \
          --terrain "$terrain" --json >"$OUT/base-$threads-${terrain%%:*}-$rep.json"
      fi
    done
  done
  "$BIN" bench --backend gpu --batch 16384 --steps "$STEPS" --json >"$OUT/gpu-$rep.json" 2>/dev/null \
    || echo '{}' >"$OUT/gpu-$rep.json"
  if [ -f "$MUJOCO_BENCH" ] && python3 -c 'import mujoco' 2>/dev/null; then
    (cd "$(dirname "$MUJOCO_BENCH")" && python3 "$(basename "$MUJOCO_BENCH")") >"$OUT/mujoco-$rep.txt" 2>&1 || true
  fi
done

REV="$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- engine kernels cli || echo -dirty)" \
BATCH=$BATCH STEPS=$STEPS python3 - "$OUT" "$REPS" > "$OUT/table.md" <<'EOF'
import glob, json, os, re, sys
out, reps = sys.argv[1], int(sys.argv[2])
def runs(pattern):
    return [json.load(open(p)) for p in sorted(glob.glob(os.path.join(out, pattern)))]
def span(xs, scale=1e6):
    xs = [x / scale for x in xs if x]
    if not xs:
        return "n/a"
    lo, hi = min(xs), max(xs)
    return f"{lo:.2f}" if abs(hi - lo) < 0.005 else f"{lo:.2f}–{hi:.2f}"
mj = {}
for p in sorted(glob.glob(os.path.join(out, "mujoco-*.txt"))):
    for line in open(p):
        m = re.search(r"nthread\D*(\d+).*?([0-9.]+(?:e[+-]?\d+)?)\s*(?:M\s*)?instance-steps/s", line)
        if m:
            v = float(m.group(2))
            mj.setdefault(int(m.group(1)), []).append(v * 1e6 if v < 1e3 else v)
import datetime, platform
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
print(f"<!-- written by scripts/cpu-bench.sh; commit {os.environ['REV']} -->")
print("# CPU throughput, one sitting\n")
print(f"`scripts/cpu-bench.sh` (REPS={reps} BATCH={os.environ.get('BATCH', '4096')} STEPS={os.environ.get('STEPS', '2000')}), "
      f"{datetime.date.today()}, {cpu}, {os.cpu_count()} cores\n")
print(f"{reps} runs each, batch and steps as given, one sitting (M instance-steps/s):\n")
base_any = bool(glob.glob(os.path.join(out, "base-*.json")))
print("| threads | terrain | " + ("baseline build | " if base_any else "") + "scalar path | lanes | lanes / scalar | results | MuJoCo peer | lanes / MuJoCo |")
print("| --- | --- | " + ("--- | " if base_any else "") + "--- | --- | --- | --- | --- | --- |")
for threads in (2, 1):
    for terrain in ("flat", "random"):
        rs = runs(f"cpu-{threads}-{terrain}-*.json")
        if not rs:
            continue
        lanes = [r["instance_steps_per_s"] for r in rs]
        scalar = [r["compare"]["scalar_instance_steps_per_s"] for r in rs]
        ratio = [r["compare"]["lanes_vs_scalar"] for r in rs]
        same = all(r["compare"]["identical"] for r in rs)
        m = mj.get(threads, [])
        vs = [l / (sum(m) / len(m)) for l in lanes] if m and terrain == "flat" else []
        base = [r["instance_steps_per_s"] for r in runs(f"base-{threads}-{terrain}-*.json")]
        print(f"| {threads} | {terrain} | " + (f"{span(base)} | " if base_any else "") + f"{span(scalar)} | {span(lanes)} | {span(ratio, 1)} | "
              f"{'bitwise identical' if same else 'DIFFER'} | {span(m) if terrain == 'flat' else ''} | "
              f"{span(vs, 1) if vs else ''} |")
print()
print("adapter:", runs("cpu-2-flat-*.json")[0]["adapter"])
pick = runs("cpu-2-flat-*.json")[0].get("simd_pick", {})
if pick.get("timings"):
    print("--simd auto picked", pick["picked"], "by", pick["by"], "(calibration, one thread: " +
          ", ".join(f"{t['simd']} {t['instance_steps_per_s'] / 1e6:.2f}" for t in pick["timings"]) + " M instance-steps/s)")
print()
print("Every lane path on 2 threads, beside `auto`, same sitting (M instance-steps/s, median of the runs):\n")
print("| path | flat | random | auto / this path, flat | random |")
print("| --- | --- | --- | --- | --- |")
import statistics
def med(xs):
    return statistics.median(xs) if xs else None
auto = {t: med([r["instance_steps_per_s"] for r in runs(f"cpu-2-{t}-*.json")]) for t in ("flat", "random")}
best = {}
for simd in ("auto", "avx512", "avx2", "sse2"):
    cells, ratios = [], []
    for t in ("flat", "random"):
        rs = runs(f"cpu-2-{t}-*.json") if simd == "auto" else runs(f"path-{simd}-{t}-*.json")
        xs = [r["instance_steps_per_s"] for r in rs]
        cells.append(span(xs))
        m = med(xs)
        if m and simd != "auto":
            best[t] = max(best.get(t, 0), m)
        ratios.append(f"{auto[t] / m:.2f}" if m and auto[t] and simd != "auto" else "")
    if cells[0] != "n/a":
        print(f"| {simd} | {cells[0]} | {cells[1]} | {ratios[0]} | {ratios[1]} |")
for t in ("flat", "random"):
    if best.get(t) and auto[t]:
        print(f"\n{t}: auto is {100 * auto[t] / best[t]:.1f}% of the fastest named path", end="")
print()
g = [r for r in runs("gpu-*.json") if r]
if g:
    print(f"GPU backend ({g[0]['adapter']}), 16,384 instances: {span([r['instance_steps_per_s'] for r in g])} M instance-steps/s")
EOF
{ cat "$OUT/table.md"; } > docs/src/results/cpu-bench.md
cat docs/src/results/cpu-bench.md
