"""Holds quadcpg's mass matrix and bias forces against MuJoCo's on the same model.

Usage: python3 mujoco_crosscheck.py CASES.json
CASES.json: {"mjcf": "<mujoco ...>", "coordinates": ["x", ...],
             "cases": [{"q": [...], "qd": [...], "M": [[...]], "bias": [...]}]}
(written by the test tests/tests/mujoco_crosscheck.rs from `quadcpg model --mjcf` and the engine).
quadcpg's coordinates are MuJoCo's joints of the same names; MuJoCo's others (the passive ankles,
which quadcpg's massless foot does not have as coordinates) are held at 0 and left out of the
comparison. Prints one JSON object: the largest absolute and relative differences of M and of the
bias, over quadcpg's coordinates.
"""
import json
import sys

import mujoco
import numpy as np

spec = json.load(open(sys.argv[1]))
m = mujoco.MjModel.from_xml_string(spec["mjcf"])
d = mujoco.MjData(m)
names = spec["coordinates"]
dof = [int(m.jnt_dofadr[m.joint(n).id]) for n in names]
qadr = [int(m.jnt_qposadr[m.joint(n).id]) for n in names]
worst = {"M_abs": 0.0, "M_rel": 0.0, "bias_abs": 0.0, "bias_rel": 0.0, "nv": int(m.nv),
         "matched": len(names)}
for case in spec["cases"]:
    d.qpos[:] = 0.0
    d.qvel[:] = 0.0
    d.qpos[qadr] = case["q"]
    d.qvel[dof] = case["qd"]
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, full)  # MuJoCo 4: (model, data, dst)
    except TypeError:
        mujoco.mj_fullM(m, full, d.qM)  # MuJoCo 3: (model, dst, qM)
    full = full[np.ix_(dof, dof)]
    bias = d.qfrc_bias[dof]
    ours_m = np.array(case["M"])
    ours_b = np.array(case["bias"])
    dm = np.abs(full - ours_m)
    db = np.abs(bias - ours_b)
    worst["M_abs"] = max(worst["M_abs"], float(dm.max()))
    worst["M_rel"] = max(worst["M_rel"], float(dm.max() / np.abs(full).max()))
    worst["bias_abs"] = max(worst["bias_abs"], float(db.max()))
    worst["bias_rel"] = max(worst["bias_rel"], float(db.max() / max(np.abs(bias).max(), 1e-9)))
print(json.dumps(worst))
