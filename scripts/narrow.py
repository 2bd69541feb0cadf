"""Narrows a campaign file's search bounds about a gain table, in place, for scripts/adaptive.sh
(FROM=best) and scripts/adaptive-round2.sh: each searched gain the table sets (and, with
--schedule, every searched Δ, at the table's value or 0) to ±10% of its range about the table's
value, at least 1% of it, within its bounds; the search then starts at their centre.

Usage: python3 scripts/narrow.py CAMPAIGN.toml TABLE.toml [--schedule]
"""
import re
import sys
import tomllib

camp, table = sys.argv[1], sys.argv[2]
schedule = "--schedule" in sys.argv[3:]
t = tomllib.load(open(table, "rb"))
vals = {k: v for k, v in t.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
if schedule:
    for g, sig in t.get("schedule", {}).items():
        for s, v in sig.items():
            vals[f"schedule.{g}.{s}"] = v
out = []
for line in open(camp):
    m = re.match(r'^("?)([a-z_0-9.]+)"? = \[([-0-9.e]+), ([-0-9.e]+)\]', line)
    if line.startswith("start = "):
        line = 'start = "center"\n'
    elif m and (m.group(2) in vals or (schedule and m.group(2).startswith("schedule."))):
        k, lo, hi = m.group(2), float(m.group(3)), float(m.group(4))
        v, r = vals.get(k, 0.0), hi - lo
        w = max(min(0.1 * r, v - lo, hi - v), 0.01 * r)
        line = f"{m.group(1)}{k}{m.group(1)} = [{max(lo, v - w)!r}, {min(hi, v + w)!r}]\n"
    out.append(line)
open(camp, "w").write("".join(out))
