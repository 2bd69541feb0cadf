"""Holds a passive flight trajectory of quadcpg against MuJoCo's on the same model.

Usage: python3 mujoco_flight.py CASES.json
CASES.json: {"mjcf": "<mujoco ...>", "dt": 0.0005, "steps": N,
             "cases": [{"q0": [...], "qd0": [...], "q": [...], "qd": [...]}]}
(written by tests/tests/mujoco_crosscheck.rs: q0/qd0 the start, q/qd quadcpg's state after N steps
of zero torque high above the ground). MuJoCo runs the same N steps with its Euler integrator,
which like quadcpg's is semi-implicit Euler with the joint damping implicit. Joint limits are
MuJoCo's own (soft constraints), so a start inside the knee range stays comparable only if the
exported range is read in the right unit. Prints one JSON object: the largest absolute
differences of q and qd over all cases.
"""
import json
import sys

import mujoco
import numpy as np

spec = json.load(open(sys.argv[1]))
m = mujoco.MjModel.from_xml_string(spec["mjcf"])
m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
m.opt.timestep = spec["dt"]
d = mujoco.MjData(m)
worst = {"q_abs": 0.0, "qd_abs": 0.0, "nv": int(m.nv), "knee_range": m.jnt_range[4].tolist(), "hip_range": m.jnt_range[3].tolist()}
for case in spec["cases"]:
    mujoco.mj_resetData(m, d)
    d.qpos[:] = case["q0"]
    d.qvel[:] = case["qd0"]
    d.ctrl[:] = 0.0
    for _ in range(spec["steps"]):
        mujoco.mj_step(m, d)
    worst["q_abs"] = max(worst["q_abs"], float(np.abs(d.qpos - np.array(case["q"])).max()))
    worst["qd_abs"] = max(worst["qd_abs"], float(np.abs(d.qvel - np.array(case["qd"])).max()))
print(json.dumps(worst))
