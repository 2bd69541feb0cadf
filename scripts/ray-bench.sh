#!/usr/bin/env bash
# Throughput of a campaign on one process against Ray workers on this machine, in one sitting:
# `quadcpg optimize` (1 and all threads), then `python -m quadcpg.ray_campaign` on a local Ray
# head with 1 worker (all threads), 1 worker (1 thread) and 3 workers (1 thread each). Prints a
# Markdown table of wall time, episodes/s and the Ray overhead per batch against the
# single-process run of the same thread count, and checks every run directory is the same; the
# table also goes to docs/src/results/ray-bench.md (the Python and Ray chapter's).
#
#   scripts/ray-bench.sh [CAMPAIGN.toml]     (default: the embedded default campaign)
#   RUNS=3 scripts/ray-bench.sh              (repeat each configuration; default 2)
#   CAMPAIGN_NAME=...                        (what the table calls the campaign)
#
# Needs the release binary (cargo build --release -p quadcpg), the package (pip install
# ./python) and Ray (pip install 'ray[default]').
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/quadcpg}
RUNS=${RUNS:-2}
CAMPAIGN=${1:-}
CORES=$(nproc)
WORK=$(mktemp -d)
trap 'ray stop --force >/dev/null 2>&1 || true; rm -rf "$WORK"' EXIT
PORT=$((20000 + RANDOM % 20000))
# Ray 2.5x turns token authentication on: the local cluster gets a fresh token of its own, which
# the drivers started here inherit (older Rays ignore it).
export RAY_AUTH_TOKEN=${RAY_AUTH_TOKEN:-$(python3 -c 'import secrets; print(secrets.token_hex(32))')}
RAY_USAGE_STATS_ENABLED=0 ray start --head --port=$PORT --node-ip-address=127.0.0.1 \
  --num-cpus=$((CORES > 3 ? CORES : 4)) --include-dashboard=false --disable-usage-stats >/dev/null
ADDR=127.0.0.1:$PORT

json_field() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$@"; }

RESULT=docs/src/results/ray-bench.md
bench() {
echo "<!-- written by scripts/ray-bench.sh ${CAMPAIGN_NAME:-${CAMPAIGN:-(the default campaign)}}; commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- engine kernels optimizer terrains cli python/src || echo -dirty); $CORES cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //') -->"
echo "# Ray against one process, one sitting"
echo
echo "Campaign: ${CAMPAIGN_NAME:-${CAMPAIGN:-the embedded default}}; RUNS=$RUNS. Each run's wall time, episodes and batches:"
echo
echo "| run | configuration | wall s | episodes | episodes/s | batches |"
echo "|---|---|---|---|---|---|"
for r in $(seq 1 "$RUNS"); do
  for threads in 1 "$CORES"; do
    out=$WORK/cli-$threads-$r
    "$BIN" optimize $CAMPAIGN --out "$out" --backend cpu --threads "$threads" --json >"$out.json" 2>/dev/null
    wall=$(json_field "$out.json" wall_s); eps=$(json_field "$out.json" episodes)
    batches=$(python3 -c "import json; s=json.load(open('$out/checkpoint.json'))['state']; v=s.get('solvers'); print(sum((v.get(k, {}) if v else s).get(k+'_batches', 0) for k in ('cma', 'refine', 'random'))+2)")
    printf "| %s | quadcpg optimize, %s thread(s) | %.1f | %s | %.0f | %s |\n" "$r" "$threads" "$wall" "$eps" \
      "$(python3 -c "print($eps/$wall)")" "$batches"
    echo "$wall $batches" >"$WORK/cli-$threads-$r.wall"
  done
  for cfg in "1 $CORES" "1 1" "3 1"; do
    set -- $cfg
    out=$WORK/ray-$1-$2-$r
    python3 -m quadcpg.ray_campaign $CAMPAIGN --out "$out" --address "$ADDR" --workers "$1" \
      --threads-per-worker "$2" --json >"$out.json" 2>/dev/null
    wall=$(json_field "$out.json" wall_s); eps=$(json_field "$out.json" episodes)
    batches=$(json_field "$out.json" batches)
    printf "| %s | Ray, %s worker(s) × %s thread(s) | %.1f | %s | %.0f | %s |\n" "$r" "$1" "$2" "$wall" "$eps" \
      "$(python3 -c "print($eps/$wall)")" "$batches"
  done
done
# Every run directory is the same, timestamps and the device line aside.
python3 - "$WORK" <<'PY'
import json, re, sys
from pathlib import Path
ts = re.compile(r"\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}Z")
def files(d):
    out = {}
    for p in sorted(Path(d).iterdir()):
        t = p.read_text()
        if p.name == "checkpoint.json":
            o = json.loads(t); o.pop("checksum"); o["state"]["provenance"]["adapter"] = ""
            t = json.dumps(o, sort_keys=True)
        out[p.name] = ts.sub("", "\n".join(l for l in t.splitlines() if "adapter" not in l))
    return out
dirs = [d for d in Path(sys.argv[1]).iterdir() if d.is_dir()]
ref = files(dirs[0])
same = all(files(d) == ref for d in dirs[1:])
print(f"\nrun directories identical (timestamps and the device line aside): {same} ({len(dirs)} runs)")
sys.exit(0 if same else 1)
PY
}
bench | tee "$WORK/table.md"
cp "$WORK/table.md" "$RESULT"
