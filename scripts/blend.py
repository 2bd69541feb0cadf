"""Writes a blend campaign: CAMPAIGN.toml's scenarios and budget, searching only the gates of a
blend ([blend.k] in engine::gains) that weighs each specialist table into BASE, from BASE itself
(every gate shut). Each specialist's shifts are its gains less BASE's (the switches excepted);
each gate's bias is searched in [-2, 2] and its weight on each signal of --signals in half its
limit (engine::gains::GATE_LIMIT over the signal's scale).

Usage: python3 scripts/blend.py CAMPAIGN.toml NAME BASE.toml SPEC.toml [SPEC.toml ...]
       [--signals pitch,pitch_rate,stumble,load_shift] > OUT.toml
"""
import re
import sys
import tomllib

SCALE = {"pitch": 0.35, "pitch_rate": 2.0, "stumble": 2.0, "load_shift": 1.0,
         "preview_rise": 0.06, "preview_rough": 0.05, "preview_face": 0.06}
GATE_LIMIT = 10.0
SWITCHES = {"stumble_literal", "knee_touchdown"}

args = sys.argv[1:]
signals = ["pitch", "pitch_rate", "stumble", "load_shift"]
if "--signals" in args:
    i = args.index("--signals")
    signals = args[i + 1].split(",")
    del args[i:i + 2]
camp, name, base_path, specs = args[0], args[1], args[2], args[3:]
if not 1 <= len(specs) <= 3:
    sys.exit("blend.py: expected 1 to 3 specialist tables (engine::gains::NGATES)")
for s in signals:
    if s not in SCALE:
        sys.exit(f"blend.py: --signals: no signal is named {s!r}; expected one of {', '.join(SCALE)}")


def gains(path):
    t = tomllib.load(open(path, "rb"))
    if t.get("schedule") or t.get("blend"):
        sys.exit(f"blend.py: {path}: expected a fixed table (no [schedule], no [blend])")
    return {k: v for k, v in t.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


base = gains(base_path)
out, skip = [], False
for line in open(camp):
    if line.startswith("["):
        skip = line.strip() == "[search.bounds]"
    if skip:
        continue
    if line.startswith("name = "):
        line = f'name = "{name}"\n'
    elif line.startswith("start = "):
        line = 'start = "table1"\n'
    out.append(line)
print("".join(out).rstrip())
print("\n# The blend's gates: each opens (weighs its table in) as its sum of the signals passes 0.")
print("[search.bounds]")
for k in range(len(specs)):
    print(f'"blend.{k}.gate.bias" = [-2.0, 2.0]')
    for s in signals:
        h = GATE_LIMIT / SCALE[s] / 2
        print(f'"blend.{k}.gate.{s}" = [{-h!r}, {h!r}]')
print(f"\n# The base table ({base_path}); each gate's shifts are a specialist's gains less its own.")
print("[search.base]")
for k, v in base.items():
    print(f"{k} = {v!r}")
for k, path in enumerate(specs):
    spec = gains(path)
    print(f"\n# {path}\n[search.base.blend.{k}.shift]")
    for g, v in spec.items():
        d = v - base.get(g, v)
        if g not in SWITCHES and d != 0.0:
            print(f"{g} = {d!r}")
