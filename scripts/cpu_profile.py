#!/usr/bin/env python3
"""Where the lane step's time goes: perf samples of `quadcpg bench`, each attributed through its
inlined call chain (addr2line -i over the release build's line tables) to a stage of the step.

    python3 scripts/cpu_profile.py PERF_DATA BINARY        # a markdown table on stdout

Used by scripts/cpu-profile.sh, which records PERF_DATA."""
import collections
import re
import subprocess
import sys

data, binary = sys.argv[1], sys.argv[2]

# Stages, in the step's order. A sample belongs to the first rule that matches its inlined chain
# (innermost frame first); the rest go to the first-level function under step_lanes.
RULES = [
    ("sin/cos (the shared polynomial)", lambda ch: "sin_cos" in ch),
    ("contact: terrain queries (walks, gathers, distances)", lambda ch: any(
        f in ch for f in ("walk_start", "vertex_at", "circle_vs_profile_lanes",
                          "capsule_vs_corners_lanes", "lower_bound"))),
    ("contact: forces, friction, sensors", lambda ch: "contact_forces" in ch or "contact_forces_into" in ch),
    ("kinematics", lambda ch: "kinematics" in ch),
    ("controller (CPG, reflexes, knee PD)", lambda ch: "controller" in ch),
    ("actuators and passive (limits, damping, end stops)", lambda ch: "actuators" in ch or "passive" in ch),
    ("mass matrix and bias", lambda ch: "mass_matrix_and_bias" in ch),
    ("solve for q̈ (LDLᵀ)", lambda ch: "solve_accelerations" in ch),
    ("integrate", lambda ch: "integrate" in ch),
    ("divergence checks (state, neural)", lambda ch: "state_is_sane" in ch or "neural_is_finite" in ch),
    ("status and metrics", lambda ch: "check_status" in ch or "accumulate_metrics" in ch),
    ("commit, and the rest of step_lanes (its own selects)", lambda ch: "step_lanes" in ch),
    ("lane refill and transposition", lambda ch: "run_queue" in ch or "put_lane" in ch or "take_lane" in ch),
]


def short(name):
    depth, out = 0, ""
    for ch in name:
        if ch == "<":
            depth += 1
        elif ch == ">":
            depth -= 1
        elif depth == 0:
            out += ch
    return out.split("::")[-1] or name


script = subprocess.run(["perf", "script", "-i", data, "-F", "ip,sym,symoff"],
                        capture_output=True, text=True, check=True).stdout
symbols = {}
for line in subprocess.run(["nm", "-C", binary], capture_output=True, text=True).stdout.splitlines():
    p = line.split(" ", 2)
    if len(p) == 3 and p[0]:
        symbols.setdefault(p[2], int(p[0], 16))
addresses, outside = [], collections.Counter()
for line in script.splitlines():
    line = line.strip().split(" ", 1)[-1]
    m = re.match(r"(.*)\+0x([0-9a-f]+)$", line)
    sym = m.group(1) if m else line
    if m and sym in symbols and "run_queue" in sym:
        addresses.append(symbols[sym] + int(m.group(2), 16))
    else:
        outside[sym] += 1
text = "".join(f"{a:#x}\n0x0\n" for a in addresses)
lines = subprocess.run(["addr2line", "-i", "-f", "-C", "-e", binary], input=text,
                       capture_output=True, text=True).stdout.splitlines()
chains, cur = [], []
for f, loc in zip(lines[0::2], lines[1::2]):
    if f == "??" and loc.startswith("??"):
        chains.append(cur)
        cur = []
    else:
        cur.append(short(f))
share = collections.Counter()
for ch in chains:
    share[next((name for name, rule in RULES if rule(ch)), "other, in the chunk loop")] += 1
for sym, n in outside.items():
    if "memmove" in sym or "memcpy" in sym or "memset" in sym:
        share["copies and clears of stage structs (memcpy, memset)"] += n
    else:
        share["other (rayon, kernel, start-up)"] += n
total = sum(share.values())
print(f"{total} samples\n")
print("| stage | share of samples |")
print("| --- | --- |")
order = [name for name, _ in RULES] + ["copies and clears of stage structs (memcpy, memset)",
                                       "other, in the chunk loop", "other (rayon, kernel, start-up)"]
for name in order:
    if share[name]:
        print(f"| {name} | {100 * share[name] / total:.1f}% |")
