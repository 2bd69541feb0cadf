# Helper for fit.py: runs `quadcpg experiment ablation --json` on a model/gains TOML and prints the table.
import json, subprocess, sys, os, tempfile
BIN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../target/release/quadcpg")
def ablation(model_toml="", gains_toml="", starts=16, duration=20, seed=5, extra=()):
    d = tempfile.mkdtemp()
    args = [BIN, "experiment", "ablation", "--json", "--seed", str(seed), "--backend", "cpu"]
    if model_toml:
        open(f"{d}/m.toml","w").write(model_toml); args += ["--model", f"{d}/m.toml"]
    if gains_toml:
        open(f"{d}/g.toml","w").write(gains_toml); args += ["--gains", f"{d}/g.toml"]
    args += list(extra)
    out = subprocess.run(args, capture_output=True, text=True)
    if out.returncode != 0:
        return None, out.stderr.strip()
    return json.loads(out.stdout), None
def table(res):
    rows = res["rows"]
    terr = []
    for r in rows:
        if r["terrain"] not in terr: terr.append(r["terrain"])
    s = "reflexes    " + " ".join(f"{t[:9]:>9}" for t in terr) + "\n"
    sets = []
    for r in rows:
        if r["reflexes"] not in sets: sets.append(r["reflexes"])
    for rs in sets:
        s += f"{rs:11} " + " ".join(f"{int(round(100*r['crossed_rate'])):>4}/{int(round(100*r['fell_rate'])):<4}" for r in rows if r["reflexes"]==rs) + "\n"
    return s
if __name__ == "__main__":
    m = open(sys.argv[1]).read() if len(sys.argv) > 1 and sys.argv[1] != "-" else ""
    g = open(sys.argv[2]).read() if len(sys.argv) > 2 else ""
    r, e = ablation(m, g)
    print(e if e else table(r))
