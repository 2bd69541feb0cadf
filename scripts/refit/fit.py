# The refit of the unstated values (README, "Walking"): a CMA-ES (pip install cma numpy) over 13
# unstated values, each candidate scored by running target/release/quadcpg simulate on flat, +-12 deg,
# the 3 cm step, the 3 cm bumps and the course (6 starts x 20 s, all reflexes).
# Usage: cargo build --release -p quadcpg && python3 scripts/refit/fit.py SEED   (log: fit_SEED.log)
# Note: the log rounds to 5 decimals, so rotor_inertia (~1e-6) prints as 0.0; the README says what was done.
import json, subprocess, sys, os, tempfile, math, time
import numpy as np, cma
BIN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../target/release/quadcpg")
TERR = {"flat":2.0, "slope:12":3.0, "slope:-12":3.0, "step:0.03":1.8, "bumps:0.03":3.1, "course":6.9}
# name, lo, hi, log
P = [("torque_gain",0.8,3.0,0),("hip_damping",0.02,0.6,1),("knee_damping",0.02,0.4,1),
     ("knee_kp",1.5,30,1),("knee_kd",0.05,1.0,1),("thigh_mass",0.1,0.45,0),("rotor",0.3e-6,3e-6,1),
     ("friction",0.6,1.0,0),("contact_damping",40,180,0),("hip_x",0.09,0.18,0),("foot_radius",0.01,0.03,0),("L",0.09,0.15,0),("knee_touchdown",0,1,0)]
def decode(z):
    out = {}
    for (n,lo,hi,lg),zi in zip(P,z):
        u = min(max(zi,0.0),1.0)
        out[n] = math.exp(math.log(lo)+u*(math.log(hi)-math.log(lo))) if lg else lo+u*(hi-lo)
    return out
def files(v, d):
    m = f"""[trunk]
mass = {5.2-4*(v['thigh_mass']+0.15)}
hip_x_fore = {v['hip_x']}
hip_x_hind = {-v['hip_x']}
[leg]
thigh_mass = {v['thigh_mass']}
foot_radius = {v['foot_radius']}
[hip_motor]
damping = {v['hip_damping']}
rotor_inertia = {v['rotor']}
[knee_motor]
damping = {v['knee_damping']}
rotor_inertia = {v['rotor']}
[contact]
friction = {v['friction']}
damping = {v['contact_damping']}
"""
    m = m.replace("[leg]\n", f"[leg]\nthigh_length = {v['L']}\nshank_length = {v['L']}\n")
    g = f"knee_touchdown = {1.0 if v['knee_touchdown']>0.5 else 0.0}\ntorque_gain = {v['torque_gain']}\nknee_kp = {v['knee_kp']}\nknee_kd = {v['knee_kd']}\n"
    open(f"{d}/m.toml","w").write(m); open(f"{d}/g.toml","w").write(g)
def evaluate(v, starts=6, seed=5, reflexes="all", terr=TERR, detail=False):
    d = tempfile.mkdtemp()
    files(v, d)
    score = 0.0; det = {}
    for t, goal in terr.items():
        out = subprocess.run([BIN,"simulate","--terrain",t,"--batch",str(starts),"--seed",str(seed),"--duration","20",
            "--json","--backend","cpu","--model",f"{d}/m.toml","--gains",f"{d}/g.toml","--reflexes",reflexes],capture_output=True,text=True)
        if out.returncode != 0:
            return -1.0, {"err": out.stderr.strip()[:200]}
        inst = json.loads(out.stdout)["instances"]
        cr = sum(i["crossed"] and not i["fell"] for i in inst)/len(inst)
        prog = sum(min(max(i["distance_m"],0)/goal,1.0) for i in inst)/len(inst)
        det[t] = (round(cr,2), round(prog,2))
        score += cr + 0.3*prog
    return score/len(terr), det
if __name__ == "__main__":
    seed = int(sys.argv[1]) if len(sys.argv)>1 else 1
    x0 = [0.09,0.35,0.73,0.18,0.45,0.57,0.62,0.55,0.64,0.33,0.02,0.17,0.5]
    es = cma.CMAEvolutionStrategy(x0, 0.15, {"bounds":[0,1],"popsize":10,"seed":seed,"verbose":-9})
    best = (-9,None)
    log = open(f"fit_{seed}.log","a")
    gen = 0
    while not es.stop() and gen < 200:
        xs = es.ask()
        fs = []
        for x in xs:
            v = decode(x); s, det = evaluate(v)
            fs.append(-s)
            if s > best[0]:
                best = (s, v)
                print(f"gen {gen} best {s:.3f} {json.dumps({k:round(val,5) for k,val in v.items()})} {det}", file=log, flush=True)
        es.tell(xs, fs)
        print(f"gen {gen} median {-np.median(fs):.3f} max {-min(fs):.3f}", file=log, flush=True)
        gen += 1
