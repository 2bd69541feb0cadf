# Refit of the unstated values, rounds 2-4 (README, "Walking"): the search space P (13 values, hip stops
# included), the cells run through `quadcpg simulate`, and the paper's reflex-set claims as cells with
# targets. Run directly it is a CMA-ES from start5.json (a point as decode() gives it; copy one of
# points/*.json there), logging to fit5_SEED.log in the working directory:
#   round 3 (adopted: points/round3_best_default.json), from points/round2_best.json:
#     REFIT_CLAIMS=0 python3 scripts/refit/cells.py 4
#   round 4 (with the claims; points/round4_claims_best.json): python3 scripts/refit/cells.py 5
import json, subprocess, sys, os, tempfile, math, time
import numpy as np, cma
BIN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../target/release/quadcpg")
TERR = {"flat":2.0, "slope:12":3.0, "slope:-12":3.0, "step:0.03":1.8, "bumps:0.03":3.1, "course":6.9}
# name, lo, hi, log
P = [("torque_gain",1.5,5.0,0),("hip_damping",0.02,0.6,1),("knee_damping",0.02,0.4,1),
     ("knee_kp",1.5,30,1),("knee_kd",0.05,1.0,1),("thigh_mass",0.1,0.45,0),("rotor",0.3e-6,3e-6,1),
     ("friction",0.6,1.0,0),("contact_damping",40,180,0),("hip_x",0.09,0.18,0),("foot_radius",0.01,0.03,0),("knee_touchdown",0,1,0),("hip_range",0.7,1.6,0)]
def decode(z):
    out = {}
    for (n,lo,hi,lg),zi in zip(P,z):
        u = min(max(zi,0.0),1.0)
        out[n] = math.exp(math.log(lo)+u*(math.log(hi)-math.log(lo))) if lg else lo+u*(hi-lo)
    return out
def encode(v):
    x = []
    for (n,lo,hi,lg) in P:
        val = v[n]
        x.append((math.log(val)-math.log(lo))/(math.log(hi)-math.log(lo)) if lg else (val-lo)/(hi-lo))
    return [min(max(t,0.01),0.99) for t in x]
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
    m += f"[hip_limits]\nmin = {-v['hip_range']}\nmax = {v['hip_range']}\n"
    g = f"knee_touchdown = {1.0 if v['knee_touchdown']>0.5 else 0.0}\ntorque_gain = {v['torque_gain']}\nknee_kp = {v['knee_kp']}\nknee_kd = {v['knee_kd']}\n"
    open(f"{d}/m.toml","w").write(m); open(f"{d}/g.toml","w").write(g)
def run_cell(d, t, starts, seed, reflexes):
    out = subprocess.run([BIN,"simulate","--terrain",t,"--batch",str(starts),"--seed",str(seed),"--duration","20",
        "--json","--backend","cpu","--model",f"{d}/m.toml","--gains",f"{d}/g.toml","--reflexes",reflexes],capture_output=True,text=True)
    if out.returncode != 0:
        return None
    inst = json.loads(out.stdout)["instances"]
    cr = sum(i["crossed"] and not i["fell"] for i in inst)/len(inst)
    prog = sum(min(max(i["distance_m"],0)/TERR[t],1.0) for i in inst)/len(inst)
    return cr, prog
# The paper's claims as cells with targets: (reflexes, terrain, kind, target)
CLAIMS = [("tsr,vsr","slope:12","min",0.75),("tsr,vsr","slope:-12","min",0.75),
          ("tsr","slope:12","max",0.25),("tsr","step:0.03","max",0.25)]
if os.environ.get("REFIT_CLAIMS", "1") == "0":
    # Round 3, the adopted one: the all-reflex cells alone.
    CLAIMS = []
def evaluate(v, starts=10, seed=11, reflexes="all", terr=TERR, detail=False):
    d = tempfile.mkdtemp()
    files(v, d)
    score = 0.0; det = {}; wsum = 0.0
    for t in terr:
        r = run_cell(d, t, starts, seed, "all")
        if r is None: return -1.0, {"err": t}
        cr, prog = r
        det[t] = (round(cr,2), round(prog,2))
        w = 2.0 if t in ("bumps:0.03", "course") else 1.0
        score += w*(cr + 0.3*prog); wsum += w
    for rs, t, kind, target in CLAIMS:
        r = run_cell(d, t, starts, seed, rs)
        if r is None: return -1.0, {"err": t}
        cr, _ = r
        det[rs+"@"+t] = round(cr,2)
        score += min(cr/target,1.0) if kind == "min" else 1.0 - max(0.0, cr-target)/(1-target)
        wsum += 1.0
    return score/wsum, det
if __name__ == "__main__":
    seed = int(sys.argv[1]) if len(sys.argv)>1 else 1
    v0 = json.load(open("start5.json"))
    x0 = encode(v0)
    es = cma.CMAEvolutionStrategy(x0, 0.08, {"bounds":[0,1],"popsize":10,"seed":seed,"verbose":-9})
    best = (-9,None)
    log = open(f"fit5_{seed}.log","a")
    gen = 0
    while not es.stop() and gen < 200:
        xs = es.ask()
        fs = []
        for x in xs:
            v = decode(x); s, det = evaluate(v)
            fs.append(-s)
            if s > best[0]:
                best = (s, v)
                print(f"gen {gen} best {s:.3f} {json.dumps(v)} {det}", file=log, flush=True)
        es.tell(xs, fs)
        print(f"gen {gen} median {-np.median(fs):.3f} max {-min(fs):.3f}", file=log, flush=True)
        gen += 1
