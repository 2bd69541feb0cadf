# Round 4 of the refit (README, "Walking"): the robust CMA-ES that produced the default model.
# Usage: cargo build --release -p quadcpg && python3 scripts/refit/robust.py SEED START.json
# (START.json: a point as cells.decode gives it; log: fit7_SEED.log, one line per candidate).
# Robust refit: each candidate is scored on K model perturbations (every searched value and the
# leg lengths and hip torque limit scaled by U(0.85, 1.15), drawn anew each generation, shared by
# the generation's candidates), plus the paper's reflex-set claims at the nominal model.
import json, sys, math, random, tempfile, subprocess
import numpy as np, cma
import cells as fit5
from cells import P, decode, encode, TERR, BIN, CLAIMS
K = 6; STARTS = 4
def files(v, d, extra):
    fit5.files(v, d)
    m = open(f"{d}/m.toml").read()
    m = m.replace("[leg]\n", f"[leg]\nthigh_length = {0.15*extra['L1']}\nshank_length = {0.15*extra['L2']}\n")
    m = m.replace("[hip_motor]\n", f"[hip_motor]\ntorque_limit = {2.0*extra['TL']}\n")
    open(f"{d}/m.toml","w").write(m)
def cells(d, starts, seed, rs, terrains):
    out = {}
    for t in terrains:
        r = fit5.run_cell(d, t, starts, seed, rs)
        if r is None: return None
        out[t] = r
    return out
def evaluate(v, perts):
    score = 0.0; wsum = 0.0; det = {}
    for k, p in enumerate(perts):
        vv = {n: (v[n]*p[n] if n not in ("knee_touchdown",) else v[n]) for n in v}
        vv['friction'] = min(vv['friction'], 0.99)
        d = tempfile.mkdtemp(); files(vv, d, p)
        res = cells(d, STARTS, 11 + k, "all", TERR)
        if res is None:
            wsum += 8.0; continue
        for t, (cr, prog) in res.items():
            w = 2.0 if t in ("bumps:0.03", "course") else 1.0
            score += w*(cr + 0.3*prog); wsum += w
            det[t] = det.get(t, 0) + cr/len(perts)
    d = tempfile.mkdtemp(); files(v, d, {'L1':1,'L2':1,'TL':1})
    for rs, t, kind, target in CLAIMS:
        r = fit5.run_cell(d, t, 8, 11, rs)
        cr = 0.0 if r is None else r[0]
        det[rs+"@"+t] = cr
        score += 2.0*(min(cr/target,1.0) if kind == "min" else 1.0 - max(0.0, cr-target)/(1-target)); wsum += 2.0
    return score/wsum, {k: round(x,2) for k, x in det.items()}
def perturbations(gen):
    rng = random.Random(1000 + gen)
    names = [n for n, *_ in P] + ['L1', 'L2', 'TL']
    ps = [{n: 1.0 for n in names}]
    for _ in range(K-1):
        ps.append({n: rng.uniform(0.85, 1.15) for n in names})
    return ps
if __name__ == "__main__":
    seed = int(sys.argv[1])
    v0 = json.load(open(sys.argv[2]))
    es = cma.CMAEvolutionStrategy(encode(v0), 0.06, {"bounds":[0,1],"popsize":10,"seed":seed,"verbose":-9})
    log = open(f"fit7_{seed}.log","a")
    gen = 0
    while not es.stop() and gen < 200:
        perts = perturbations(gen)
        xs = es.ask()
        fs = []
        for x in xs:
            v = decode(x); s, det = evaluate(v, perts)
            fs.append(-s)
            print(f"gen {gen} score {s:.3f} {json.dumps(v)} {det}", file=log, flush=True)
        es.tell(xs, fs)
        print(f"gen {gen} median {-np.median(fs):.3f} max {-min(fs):.3f}", file=log, flush=True)
        gen += 1
