"""Holds a passive flight trajectory of quadcpg against MuJoCo's on the same model.

Usage: python3 mujoco_flight.py CASES.json
CASES.json: {"mjcf": "<mujoco ...>", "dt": 0.0005, "steps": N, "coordinates": ["x", ...],
             "cases": [{"q0": [...], "qd0": [...], "q": [...], "qd": [...]}]}
(written by tests/tests/mujoco_crosscheck.rs: q0/qd0 the start, q/qd quadcpg's state after N steps
of zero torque high above the ground). MuJoCo runs the same N steps with its Euler integrator,
which like quadcpg's is semi-implicit Euler with the joint damping implicit. Joint limits are
MuJoCo's own (soft constraints), so a start inside the knee range stays comparable only if the
exported range is read in the right unit. quadcpg's coordinates are MuJoCo's joints of the same
names; MuJoCo's others (the passive ankles, whose massless foot quadcpg has no coordinate for)
start at 0 at rest and are left out of the comparison. Prints one JSON object: the largest
absolute differences of q and qd over all cases.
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
names = spec["coordinates"]
dof = [int(m.jnt_dofadr[m.joint(n).id]) for n in names]
qadr = [int(m.jnt_qposadr[m.joint(n).id]) for n in names]
worst = {"q_abs": 0.0, "qd_abs": 0.0, "nv": int(m.nv),
         "knee_range": m.jnt_range[m.joint("LF_knee").id].tolist(),
         "hip_range": m.jnt_range[m.joint("LF_hip").id].tolist()}
for case in spec["cases"]:
    mujoco.mj_resetData(m, d)
    d.qpos[qadr] = case["q0"]
    d.qvel[dof] = case["qd0"]
    d.ctrl[:] = 0.0
    for _ in range(spec["steps"]):
        mujoco.mj_step(m, d)
    worst["q_abs"] = max(worst["q_abs"], float(np.abs(d.qpos[qadr] - np.array(case["q"])).max()))
    worst["qd_abs"] = max(worst["qd_abs"], float(np.abs(d.qvel[dof] - np.array(case["qd"])).max()))
print(json.dumps(worst))
