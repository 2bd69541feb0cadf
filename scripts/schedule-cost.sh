#!/usr/bin/env bash
# What the sensed signals and the gain schedule cost the CPU lane step, in one sitting: `bench`
# (2 threads, `--simd auto`) on flat and random terrain, runs interleaved, for
#   - Table 1 (the signals stage runs for every table; no schedule);
#   - the shipped preview table without its schedule (`docs/preview-round2.toml`, its [schedule]
#     cut: the same fixed gains);
#   - the same table with its schedule (every lane scheduled);
#   - the same table with a null schedule: every Δ of its schedule replaced by ±1e-20, so that
#     the stage adds every term the schedule names but each gain rounds to the table's own and
#     the robots walk as without it (the stage's cost alone, where the real schedule also walks
#     differently);
#   - the same with a blend gate added (every lane scheduled and blended);
#   - Table 1 on BASELINE_BIN, if given (a build from before the signals, e.g. 01afe78).
# Writes docs/src/results/schedule-cost.md.
#
#   scripts/schedule-cost.sh
#   REPS=7 BASELINE_BIN=/tmp/pre-signals/quadcpg scripts/schedule-cost.sh
set -euo pipefail
cd "$(dirname "$0")/.."
REPS=${REPS:-5}
BATCH=${BATCH:-4096}
STEPS=${STEPS:-2000}
TABLE=${TABLE:-docs/preview-round2.toml}
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p quadcpg
  BIN=target/release/quadcpg
fi
source scripts/stamp.sh
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
# The fixed table: every line before the first section header.
sed '/^\[/,$d' "$TABLE" >"$OUT/fixed.toml"
cp "$TABLE" "$OUT/scheduled.toml"
sed -E '/^\[schedule/,$ s/^([a-z_]+) = (-?)[0-9][0-9.eE+-]*.*/\1 = \21e-20/' "$TABLE" >"$OUT/null.toml"
{ cat "$TABLE"; printf '\n[blend.0]\ngate = { bias = -0.5, stumble = 2.0, pitch = 3.0 }\nshift = { u0 = 1.0, k_tsr = 2.0, knee_swing_gain = 0.2 }\n'; } >"$OUT/blended.toml"

for rep in $(seq "$REPS"); do
  for terrain in flat random:7:0.6; do
    t=${terrain%%:*}
    run() {
      "$1" bench --backend cpu --threads 2 --batch "$BATCH" --steps "$STEPS" --terrain "$terrain" \
        --json "${@:3}" >"$OUT/$2-$t-$rep.json"
    }
    run "$BIN" table1
    run "$BIN" fixed --gains "$OUT/fixed.toml"
    run "$BIN" scheduled --gains "$OUT/scheduled.toml"
    run "$BIN" null --gains "$OUT/null.toml"
    run "$BIN" blended --gains "$OUT/blended.toml"
    if [ -n "${BASELINE_BIN:-}" ]; then
      run "$BASELINE_BIN" baseline
    fi
  done
done

# The null schedule walks as the fixed table does (each gain rounds to the table's own).
for k in fixed null; do
  "$BIN" simulate --backend cpu --gains "$OUT/$k.toml" --terrain random:7:0.6 --batch 16 \
    --duration 10 --json >"$OUT/walk-$k.json"
done

python3 - "$OUT" "$REPS" "$BATCH" "$STEPS" "$TABLE" "$rev" "$machine" "${BASELINE_BIN:-}" \
  >docs/src/results/schedule-cost.md <<'EOF'
import glob, json, os, statistics, sys
out, reps, batch, steps, table, rev, machine, baseline = sys.argv[1:9]
def rates(name, t):
    return [json.load(open(p))["instance_steps_per_s"]
            for p in sorted(glob.glob(os.path.join(out, f"{name}-{t}-*.json")))]
rows = [("table1", "Table 1 (signals sensed, no schedule)"),
        ("fixed", f"`{table}` without its schedule"),
        ("scheduled", f"`{table}` with its schedule"),
        ("null", "the same with a null schedule (every Δ ±1e-20: the stage's cost, the same walk)"),
        ("blended", "the same with a blend gate")]
if baseline:
    rows.append(("baseline", "Table 1 on the baseline build"))
adapter = json.load(open(glob.glob(os.path.join(out, "table1-flat-*.json"))[0]))["adapter"]
print(f"<!-- written by scripts/schedule-cost.sh; commit {rev} -->")
print("# What the signals and the schedule cost the lane step\n")
print(f"Written by `REPS={reps} BATCH={batch} STEPS={steps} scripts/schedule-cost.sh`"
      + (f" (BASELINE_BIN={baseline})" if baseline else "")
      + f" at commit {rev}, on {machine}: `bench --backend cpu --threads 2`, {adapter}; "
      "runs interleaved in one sitting, rates in instance-steps/s (steps taken over wall time). "
      "Each ratio is to the fixed table's on the same terrain: medians, and best runs (this "
      "machine is noisy; a best run is the least disturbed).\n")
for t, name in (("flat", "flat ground"), ("random", "random terrain (random:7:0.6)")):
    med = {k: statistics.median(rates(k, t)) for k, _ in rows}
    best = {k: max(rates(k, t)) for k, _ in rows}
    print(f"## On {name}\n")
    print("| table | median | best | median / fixed | best / fixed |")
    print("| --- | --- | --- | --- | --- |")
    for k, label in rows:
        print(f"| {label} | {med[k]:.3e} | {best[k]:.3e} | {med[k] / med['fixed']:.3f} "
              f"| {best[k] / best['fixed']:.3f} |")
    print()
walk = lambda k: json.load(open(os.path.join(out, f"walk-{k}.json")))["instances"]
same = walk("null") == walk("fixed")
print(f"The null schedule's walk: `simulate --terrain random:7:0.6 --batch 16 --duration 10 --json` "
      f"gives {'the same' if same else 'NOT the same'} result for every instance as the fixed table "
      "(fell, crossed, times, distance, speed, period, …).")
EOF
cat docs/src/results/schedule-cost.md
