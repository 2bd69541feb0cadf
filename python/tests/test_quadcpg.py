"""The Python package against the command line: the same simulations, evaluations and
campaign run directories, bad input as ValueError with the CLI's messages."""

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import quadcpg
from conftest import TINY, assert_same_run_dir, run_cli, run_dir


def test_the_package_is_built_from_this_tree(quadcpg_bin):
    out = run_cli(quadcpg_bin, "optimize", "--print-default").stdout
    assert quadcpg.DEFAULT_CAMPAIGN == out
    assert quadcpg.VERSION == quadcpg.__version__ == "0.1.0"
    assert len(quadcpg.COORDINATES) == 11 and quadcpg.COORDINATES[0] == "x"


def test_the_presets_are_the_command_lines(quadcpg_bin):
    names = run_cli(quadcpg_bin, "optimize", "--list-presets").stdout.split("\n")
    names = [line.split()[0] for line in names if line.strip()]
    assert sorted(names) == sorted(quadcpg.PRESETS) and names[0] == "frontier-preview-round2"
    assert quadcpg.PRESETS["frontier-preview-round2"] == quadcpg.DEFAULT_CAMPAIGN
    for name, text in quadcpg.PRESETS.items():
        out = run_cli(quadcpg_bin, "optimize", "--preset", name, "--print-default").stdout
        assert out == text, name


def test_simulate_gives_the_command_lines_episodes_bit_for_bit(quadcpg_bin):
    args = dict(terrain="random:3:0.5", batch=12, duration=6.0, seed=4)
    py = quadcpg.simulate(**args)
    cli = json.loads(
        run_cli(
            quadcpg_bin, "simulate", "--terrain", args["terrain"], "--batch", 12,
            "--duration", 6, "--seed", 4, "--backend", "cpu", "--json",
        ).stdout
    )
    assert py["terrain"] == [i["terrain"] for i in cli["instances"]]
    assert len(set(py["terrain"])) == 12, "random:SEED:D gives each instance its own terrain"
    for key in ["fell", "crossed", "success", "distance_m", "speed_mps", "period_s",
                "joule_loss_j", "t_cross_s", "phase", "x_start_m"]:
        want = [i[key] for i in cli["instances"]]
        got = py[key]
        if got.dtype == np.float32:
            want = np.array([np.nan if w is None else w for w in want], dtype=np.float32)
            np.testing.assert_array_equal(got, want, err_msg=key)
        else:
            assert got.tolist() == want, key
    assert py["steps"] == cli["summary"]["steps"] == 12000
    assert py["q"].shape == (12, 11) and py["q"].dtype == np.float32
    # The check has teeth: the starts and terrains differ, and so do the outcomes.
    assert len(set(py["distance_m"].tolist())) == 12


def test_a_batch_stepped_in_pieces_with_a_trace_ends_as_one_run():
    whole = quadcpg.Batch(terrain="step:0.03", batch=5, seed=2)
    whole.step(3000)
    pieces = quadcpg.Batch(terrain="step:0.03", batch=5, seed=2)
    trace = pieces.step(1000, record=[4, 1])
    pieces.step(1500)
    pieces.step(500, record=[0])
    np.testing.assert_array_equal(whole.q, pieces.q)
    np.testing.assert_array_equal(whole.qd, pieces.qd)
    np.testing.assert_array_equal(whole.time, pieces.time)
    assert trace.shape == (1001, 2, 23)
    # Row 0 is the start; after 1000 steps of 0.5 ms the trace's time is 0.5 s.
    assert trace[0, 0, 0] == 0.0 and abs(trace[-1, 0, 0] - 0.5) < 1e-5
    early = quadcpg.Batch(terrain="step:0.03", batch=5, seed=2)
    early.step(1000)
    np.testing.assert_array_equal(trace[-1, 0, 1:12], early.q[4])
    np.testing.assert_array_equal(trace[-1, 1, 12:], early.qd[1])
    # The scalar path gives the same bits as the SIMD lanes.
    scalar = quadcpg.Batch(terrain="step:0.03", batch=5, seed=2, simd="none", threads=1)
    scalar.step(3000)
    np.testing.assert_array_equal(whole.q, scalar.q)
    e = whole.episodes()
    assert set(e) >= {"success", "distance_m", "period_s", "phase"}
    assert e["distance_m"].shape == (5,)


def test_gains_and_models_come_from_dicts_or_the_same_files(tmp_path):
    toml = tmp_path / "g.toml"
    toml.write_text("k_tsr = 6.0\nk_er = 2.0\n")
    js = tmp_path / "g.json"
    js.write_text('{"k_tsr": 6.0, "k_er": 2.0}')
    runs = [quadcpg.simulate(batch=3, duration=3.0, gains=g) for g in
            [{"k_tsr": 6.0, "k_er": 2.0}, str(toml), js]]
    for r in runs[1:]:
        np.testing.assert_array_equal(r["q"], runs[0]["q"])
    table1 = quadcpg.simulate(batch=3, duration=3.0)
    assert not np.array_equal(table1["q"], runs[0]["q"])
    heavy = quadcpg.simulate(batch=3, duration=3.0, model={"trunk": {"mass": 4.5}})
    assert not np.array_equal(table1["q"], heavy["q"])


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: quadcpg.simulate(terrain="slope:99"), "terrain:"),
        (lambda: quadcpg.simulate(gains={"k_tsr": -1.0}), "gains: k_tsr"),
        (lambda: quadcpg.simulate(gains={"ktsr": 1.0}), "gains: ktsr: unknown field"),
        (lambda: quadcpg.simulate(gains="/nonexistent/g.toml"), "gains /nonexistent/g.toml: cannot read the file"),
        (lambda: quadcpg.simulate(model={"leg": {"thigh_length": 0.0}}), "model: leg.thigh_length"),
        (lambda: quadcpg.simulate(reflexes="tsr,nope"), "reflexes"),
        (lambda: quadcpg.simulate(controller="walk"), "controller"),
        (lambda: quadcpg.simulate(duration=0.0), "duration 0"),
        (lambda: quadcpg.simulate(batch=0), "batch"),
        (lambda: quadcpg.simulate(simd="avx9"), "simd avx9"),
        (lambda: quadcpg.simulate(gains=3), "gains: expected None, a dict or a path"),
        (lambda: quadcpg.Batch(batch=2).step(1, record=[2]), "record: instance 2"),
        (lambda: quadcpg.evaluate(campaign_toml="[scenarios]\nduration_s = -1.0\n"), "campaign_toml: scenarios.duration_s"),
        (lambda: quadcpg.simulate(friction=0.0), "friction"),
        (lambda: quadcpg.simulate(push="abc"), "push"),
        (lambda: quadcpg.simulate(push="0.5", duration=2.0), "drawn from [2, 3] s"),
        (lambda: quadcpg.simulate(payload=-9.0), "payload"),
        (lambda: quadcpg.envelope(families=["hill"]), "unknown family"),
        (lambda: quadcpg.envelope(points=0), "empty grid"),
        (lambda: quadcpg.simulate(push="1e9"), "outside [-3, 3] m/s"),
        (lambda: quadcpg.simulate(friction=80.0), "outside [0.01, 2]"),
        (lambda: quadcpg.simulate(terrain="step:2"), "outside (0, 0.15] m"),
        (
            lambda: quadcpg.simulate(model={"leg": {"thigh_length": 0.05, "shank_length": 0.05}},
                                     terrain="step:0.15"),
            "more than the model's leg",
        ),
        # A schedule names its field: an unknown gain or signal, a non-finite Δ, a Δ out of
        # range, a switch.
        (
            lambda: quadcpg.simulate(gains={"schedule": {"u00": {"pitch": 1.0}}}),
            "u00",
        ),
        (
            lambda: quadcpg.simulate(gains={"schedule": {"u0": {"pich": 1.0}}}),
            "schedule.u0.pich",
        ),
        (
            lambda: quadcpg.simulate(gains={"schedule": {"u0": {"pitch": float("nan")}}}),
            "schedule.u0.pitch",
        ),
        (
            lambda: quadcpg.simulate(gains={"schedule": {"u0": {"pitch": 1e6}}}),
            "schedule.u0.pitch",
        ),
        (
            lambda: quadcpg.simulate(gains={"schedule": {"knee_touchdown": {"stumble": 0.1}}}),
            "switch",
        ),
        # The entrainment drives a pendulum and senses nothing: a schedule is refused, not
        # ignored.
        (
            lambda: quadcpg.section3("entrainment", gains={"schedule": {"u0": {"pitch": 1.0}}}),
            "gains: schedule.u0.pitch: experiment entrainment cannot use a [schedule]",
        ),
        # So does a blend: a gate past the last, an input out of range.
        (
            lambda: quadcpg.simulate(gains={"blend": {"3": {"gate": {"bias": 1.0}}}}),
            "blend.3",
        ),
        (
            lambda: quadcpg.simulate(gains={"blend": {"0": {"gate": {"stumble": 9.0}}}}),
            "blend.0.gate.stumble",
        ),
    ],
)
def test_bad_input_raises_value_error_with_one_line(call, message):
    with pytest.raises(ValueError) as e:
        call()
    text = str(e.value)
    assert message in text, text
    assert "\n" not in text


def _bad_files(d):
    """Bad input files, by name."""
    files = {
        "gains_value.toml": "k_tsr = -1.0\n",
        "gains_syntax.toml": "k_tsr = = 1.0\n",
        "gains_field.toml": "ktsr = 1.0\n",
        "model_field.toml": "[leg]\nthigh_length = 0.0\n",
        "model_syntax.toml": "[trunk\nmass = 3.0\n",
        "campaign_field.toml": "[scenarios]\nduration_s = -1.0\n",
        "table1.toml": "",
    }
    for name, text in files.items():
        (d / name).write_text(text)
    return {name: str(d / name) for name in files}


# (the command line's arguments, the same input through Python), with {name} a bad file and
# NAME=VALUE an environment variable set for both.
BAD_INPUTS = [
    (["simulate", "--gains", "{gains_value.toml}"], lambda f: quadcpg.simulate(gains=f["gains_value.toml"])),
    (["simulate", "--gains", "{gains_syntax.toml}"], lambda f: quadcpg.simulate(gains=f["gains_syntax.toml"])),
    (["simulate", "--gains", "{gains_field.toml}"], lambda f: quadcpg.simulate(gains=f["gains_field.toml"])),
    (["simulate", "--gains", "/nonexistent/g.toml"], lambda f: quadcpg.simulate(gains="/nonexistent/g.toml")),
    (["simulate", "--model", "{model_field.toml}"], lambda f: quadcpg.simulate(model=f["model_field.toml"])),
    (["simulate", "--model", "{model_syntax.toml}"], lambda f: quadcpg.simulate(model=f["model_syntax.toml"])),
    (["simulate", "--reflexes", "tsr,nope"], lambda f: quadcpg.simulate(reflexes="tsr,nope")),
    (["simulate", "--terrain", "slope:99"], lambda f: quadcpg.simulate(terrain="slope:99")),
    (["simulate", "--duration", "0.00001"], lambda f: quadcpg.simulate(duration=1e-5)),
    (["simulate", "--duration", "1", "QUADCPG_SIMD=avx9"], lambda f: quadcpg.simulate(duration=1.0)),
    (["simulate", "--push", "abc"], lambda f: quadcpg.simulate(push="abc")),
    (["simulate", "--friction", "0"], lambda f: quadcpg.simulate(friction=0.0)),
    (["simulate", "--payload", "-9"], lambda f: quadcpg.simulate(payload=-9.0)),
    (["evaluate", "--gains", "{table1.toml}", "--campaign", "{campaign_field.toml}"],
     lambda f: quadcpg.evaluate(campaign=f["campaign_field.toml"])),
]


@pytest.mark.parametrize("args, call", BAD_INPUTS, ids=lambda v: " ".join(v) if isinstance(v, list) else "")
def test_bad_input_messages_are_the_command_lines(quadcpg_bin, tmp_path, monkeypatch, args, call):
    """The same bad input gives the same one line through both front ends, but for how each
    spells the argument (`--gains` and `gains`)."""
    files = _bad_files(tmp_path)
    env = dict(a.split("=", 1) for a in args if "=" in a)
    argv = [files[a[1:-1]] if a.startswith("{") else a for a in args if "=" not in a]
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    cli = run_cli(quadcpg_bin, *argv, check=False)
    assert cli.returncode == 2, cli.stderr
    line = cli.stderr.strip().splitlines()[-1]
    assert line.startswith("quadcpg: "), line
    cli_message = line[len("quadcpg: "):]
    if cli_message.startswith("--"):
        cli_message = cli_message[2:]
    with pytest.raises(ValueError) as e:
        call(files)
    assert str(e.value) == cli_message


def test_evaluate_gives_the_command_lines_json(quadcpg_bin, tmp_path):
    g = tmp_path / "g.toml"
    g.write_text("k_tsr = 7.0\n")
    py = quadcpg.evaluate(gains=str(g), episodes=60, seed=3, threads=2)
    cli = json.loads(
        run_cli(quadcpg_bin, "evaluate", "--gains", g, "--episodes", 60, "--seed", 3,
                "--backend", "cpu", "--threads", 2, "--json").stdout
    )
    assert py == cli
    assert 0.0 < py["success_rate"] < 1.0 and py["table1"] is not None


def test_a_campaign_asked_and_told_writes_the_command_lines_run_directory(cli_tiny, tmp_path):
    worker = quadcpg.Worker(threads=1)
    c = quadcpg.Campaign(tmp_path / "py", campaign=TINY, adapter=worker.adapter)
    stages = []
    while (batch := c.ask()) is not None:
        assert c.ask().to_json() == batch.to_json(), "asking again gives the same batch"
        # Items in uneven pieces, run last first, shipped through pickle as to a worker.
        n = len(batch)
        cuts = sorted({0, n, n // 3, n // 3 + 1, (2 * n) // 3})
        shipped = pickle.loads(pickle.dumps(batch))
        parts = [pickle.loads(pickle.dumps(worker.run(shipped, a, b)))
                 for a, b in reversed(list(zip(cuts, cuts[1:])))]
        if len(parts) > 2:
            with pytest.raises(ValueError, match="missing or told twice"):
                c.tell(parts[:1] + parts[2:])
            with pytest.raises(ValueError, match="missing or told twice"):
                c.tell(parts + parts[-1:])
        with pytest.raises(ValueError, match="outcomes for a batch of"):
            c.tell(parts[1:])
        stages.append(c.tell(parts)[0])
    assert c.done and c.ask() is None
    assert stages == ["cma", "cma", "refine", "refine", "random", "random", "random",
                      "select", "test"]
    assert_same_run_dir(cli_tiny, tmp_path / "py")
    # The comparison has teeth: another seed's campaign is another directory.
    other = tmp_path / "other"
    c2 = quadcpg.Campaign(other, campaign_toml=TINY.read_text().replace("seed = 11", "seed = 12"),
                          adapter=worker.adapter)
    c2.run(worker)
    assert run_dir(other)["history.csv"] != run_dir(cli_tiny)["history.csv"]


def test_a_campaign_holds_its_directory_against_other_writers_until_done_or_dropped(cli_tiny, quadcpg_bin, tmp_path):
    out, pid = tmp_path / "held", os.getpid()
    worker = quadcpg.Worker(threads=1)
    c = quadcpg.Campaign(out, campaign=TINY, adapter=worker.adapter)
    batch = c.ask()
    c.tell(worker.run(batch, 0, len(batch)))
    assert (out / "run.lock").read_text().strip() == str(pid), "the lock names its holder"
    for again in (lambda: quadcpg.Campaign(out, resume=True),
                  lambda: quadcpg.Campaign.check(out, resume=True),
                  lambda: quadcpg.Campaign(out, campaign=TINY)):
        with pytest.raises(ValueError, match=f"in use by process {pid}"):
            again()
    r = run_cli(quadcpg_bin, "optimize", "--out", out, "--resume", "--backend", "cpu", check=False)
    assert r.returncode == 2 and f"is in use by process {pid}" in r.stderr, r.stderr
    del c  # dropped: released
    c = quadcpg.Campaign(out, resume=True, adapter=worker.adapter)
    c.run(worker)
    assert c.done and (out / "run.lock").read_text() == "", "released once done"
    assert_same_run_dir(cli_tiny, out, resumed=True)


def test_a_campaign_refuses_a_used_directory_and_a_different_campaign_on_resume(cli_tiny, tmp_path):
    with pytest.raises(ValueError, match="not empty"):
        quadcpg.Campaign(cli_tiny)
    before = run_dir(cli_tiny)
    with pytest.raises(ValueError, match="differs from the campaign"):
        quadcpg.Campaign(cli_tiny, campaign_toml="name = \"other\"\n", resume=True)
    with pytest.raises(ValueError, match="nothing to resume"):
        quadcpg.Campaign(tmp_path / "none", resume=True)
    assert run_dir(cli_tiny) == before, "nothing was written"


DRIVER = """
import sys, quadcpg
out, resume = sys.argv[1], sys.argv[2] == "resume"
w = quadcpg.Worker(threads=1)
c = quadcpg.Campaign(out, campaign={tiny!r}, adapter=w.adapter, resume=resume)
while (b := c.ask()) is not None:
    c.tell(w.run(b))
    print(c.stage, flush=True)
"""


def test_a_driver_killed_with_sigkill_resumes_to_the_same_result(cli_tiny, tmp_path):
    out = tmp_path / "killed"
    script = DRIVER.format(tiny=str(TINY))
    p = subprocess.Popen([sys.executable, "-c", script, str(out), "fresh"],
                         stdout=subprocess.PIPE, text=True)
    # Kill it once a few batches are told (the checkpoint on disk is then mid-campaign).
    for _ in range(3):
        assert p.stdout.readline(), "the driver ended early"
    p.send_signal(signal.SIGKILL)
    p.wait()
    state = json.loads((out / "checkpoint.json").read_text())["state"]
    assert state["stage"] != "done"
    assert not (out / "best.toml").exists()
    r = subprocess.run([sys.executable, "-c", script, str(out), "resume"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert_same_run_dir(cli_tiny, out, resumed=True)
    resumes = json.loads((out / "checkpoint.json").read_text())["state"]["provenance"]["resumes"]
    assert len(resumes) == 1


def test_episodes_gives_per_episode_outcomes_that_evaluate_summarises():
    tables = [None, {"k_tsr": 4.0, "k_er": 0.0}]
    r = quadcpg.episodes(tables, episodes=60, seed=3, threads=2)
    assert r["success"].shape == (2, 60) and r["progress"].dtype == np.float64
    assert len(r["family"]) == 60 and r["difficulty"].shape == (60,)
    # Table 1's row is what evaluate scores on the same held-out scenarios.
    e = quadcpg.evaluate(episodes=60, seed=3, table1=False, threads=2)
    assert e["scenario_hash"] == r["scenario_hash"]
    assert r["success"][0].sum() == e["successes"]
    assert r["success_rate"][0] == e["success_rate"]
    # The two tables differ, and a success means the goal line was crossed.
    assert not np.array_equal(r["progress"][0], r["progress"][1])
    assert not (r["success"] & ~r["crossed"]).any()
    assert np.isnan(r["t_cross_s"][~r["crossed"]]).all()
    with pytest.raises(ValueError, match="split"):
        quadcpg.episodes(split="training")


def test_the_engine_releases_the_gil_while_it_runs():
    """With preemption switched off, the main thread can run only while the worker waits. It
    counts while a simulation runs on the worker: a run that held the GIL would leave the count
    where it was."""
    import sys
    import threading

    counter = [0]
    seen = {}
    done = threading.Event()

    def work():
        seen["before"] = counter[0]
        quadcpg.simulate(terrain="flat", batch=16, duration=2.0, threads=1)
        seen["after"] = counter[0]
        done.set()

    old = sys.getswitchinterval()
    sys.setswitchinterval(100.0)
    try:
        t = threading.Thread(target=work)
        t.start()
        while not done.is_set():
            counter[0] += 1
            time.sleep(0)  # hands the GIL over, so that the worker goes on
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert seen["after"] > seen["before"], seen


def test_envelope_gives_the_command_lines_curves(quadcpg_bin, tmp_path):
    g = tmp_path / "reach.toml"
    g.write_text("knee_swing_offset = 0.7\n")
    args = dict(families=["step", "push-backward"], points=3, starts=6, duration=8.0, seed=2)
    py = quadcpg.envelope(tables={"reach": str(g)}, threads=2, **args)
    cli = json.loads(
        run_cli(quadcpg_bin, "experiment", "envelope", "--family", "step", "--family",
                "push-backward", "--points", 3, "--starts", 6, "--duration", 8, "--seed", 2,
                "--gains", f"reach={g}", "--backend", "cpu", "--threads", 2, "--json").stdout
    )
    for key in ["curves", "starts", "duration_s", "seed", "episodes"]:
        assert py[key] == cli[key], key
    assert [c["table"] for c in py["curves"]] == ["Table 1", "Table 1", "reach", "reach"]
    rates = [p["success_rate"] for c in py["curves"] for p in c["points"]]
    assert len(set(rates)) > 1, "the severities change the outcomes"


def test_envelope_widens_a_grid_that_holds_to_its_end_as_the_command_line_does(quadcpg_bin):
    args = dict(families=["payload"], points=2, starts=4, duration=20.0, seed=1, threads=2)
    py = quadcpg.envelope(**args)
    cli = json.loads(
        run_cli(quadcpg_bin, "experiment", "envelope", "--family", "payload", "--points", 2,
                "--starts", 4, "--duration", 20, "--seed", 1, "--backend", "cpu", "--threads", 2,
                "--json").stdout
    )
    assert py["curves"] == cli["curves"]
    values = [p["value"] for p in py["curves"][0]["points"]]
    assert values == [0.0, 150.0, 200.0], "Table 1 holds +150%: widened to the +200% limit"
    fixed = quadcpg.envelope(extend=False, **args)
    assert [p["value"] for p in fixed["curves"][0]["points"]] == [0.0, 150.0]
    assert fixed["curves"][0]["edge90"]["beyond"] == "most-severe"


def test_a_push_and_friction_in_a_batch_are_the_command_lines():
    plain = quadcpg.simulate(batch=3, duration=4.0, seed=5)
    pushed = quadcpg.simulate(batch=3, duration=4.0, seed=5, push="-0.6")
    assert not np.array_equal(plain["distance_m"], pushed["distance_m"])
    zero = quadcpg.simulate(batch=3, duration=4.0, seed=5, push="0@2")
    np.testing.assert_array_equal(plain["q"], zero["q"])


def test_sensitivity_gives_the_command_lines_json(quadcpg_bin, tmp_path):
    py = quadcpg.sensitivity(values="hip_motor.damping,ankle.stiffness", lhs=2, starts=2,
                             duration=3.0, seed=4, threads=2)
    cli = json.loads(
        run_cli(quadcpg_bin, "experiment", "sensitivity", "--values",
                "hip_motor.damping,ankle.stiffness", "--lhs", 2, "--starts", 2, "--duration", 3,
                "--seed", 4, "--backend", "cpu", "--threads", 2, "--out", tmp_path / "s",
                "--json").stdout
    )
    files = cli.pop("files")
    assert len(files) == 4
    assert py == cli
    assert [v["name"] for v in py["values"]] == ["hip_motor.damping", "ankle.stiffness"]
    assert len(py["lhs"]) == 2 and py["starts"] == 2


def test_section3_gives_the_command_lines_json_and_files(quadcpg_bin, tmp_path):
    py = quadcpg.section3("cpg-period", starts=2, duration=3.0, threads=2)
    out = tmp_path / "s3"
    cli = json.loads(
        run_cli(quadcpg_bin, "experiment", "cpg-period", "--starts", 2, "--duration", 3,
                "--backend", "cpu", "--threads", 2, "--out", out, "--json").stdout
    )
    paths = cli.pop("files")
    files, summary = py.pop("files"), py.pop("summary")
    assert py == cli
    # The same files, with the same contents as the command wrote.
    assert sorted(Path(p).name for p in paths) == sorted(files)
    assert sorted(files) == ["cpg-period-energy.svg", "cpg-period.csv", "cpg-period.svg",
                             "summary.md"]
    for p in paths:
        assert Path(p).read_text() == files[Path(p).name], p
    assert files["summary.md"] == summary and summary.startswith("# Fig. 6")
    assert py["experiment"] == "cpg-period" and py["starts"] == 2 and py["reflexes"] == "tsr"
    with pytest.raises(ValueError, match="name: .*expected entrainment, leg-length or cpg-period"):
        quadcpg.section3("fig7")


def test_ablation_gives_the_command_lines_json(quadcpg_bin):
    py = quadcpg.ablation(terrains=["flat", "step:0.03"], reflex_sets=["tsr", "all"], starts=3,
                          duration=6.0, seed=5, threads=2)
    cli = json.loads(
        run_cli(quadcpg_bin, "experiment", "ablation", "--terrain", "flat", "--terrain",
                "step:0.03", "--reflex-set", "tsr", "--reflex-set", "all", "--starts", 3,
                "--duration", 6, "--seed", 5, "--backend", "cpu", "--threads", 2, "--json").stdout
    )
    assert cli.pop("backend") == "cpu"
    assert cli.pop("adapter").startswith("CPU")
    assert py == cli
    assert [(r["reflexes"], r["terrain"]) for r in py["rows"]] == [
        ("tsr", "flat"), ("tsr", "step:0.03"), ("all", "flat"), ("all", "step:0.03")]
    with pytest.raises(ValueError, match="reflex_sets \"tsr,nope\""):
        quadcpg.ablation(reflex_sets=["tsr,nope"])


def _csv_rows(path):
    """The rows of a CSV quadcpg wrote, read by Python's csv module (best.csv's `#` provenance
    lines are comments)."""
    import csv

    lines = [ln for ln in path.read_text().splitlines(keepends=True) if not ln.startswith("#")]
    return list(csv.reader(lines))


def test_every_csv_round_trips_through_pythons_csv_module(quadcpg_bin, tmp_path, cli_tiny):
    label = 'a, "b"'
    env = tmp_path / "envelope.csv"
    run_cli(quadcpg_bin, "experiment", "envelope", "--family", "step", "--points", 2, "--starts",
            2, "--duration", 4, "--backend", "cpu", "--gains",
            f"{label}={Path(__file__).parents[2] / 'docs' / 'frontier-best.toml'}", "--csv", env)
    rows = _csv_rows(env)
    assert rows[0][:2] == ["table", "family"]
    assert {r[0] for r in rows[1:]} == {"Table 1", label}, "the comma and the quotes survive"
    run_cli(quadcpg_bin, "simulate", "--batch", 1, "--duration", 2, "--backend", "cpu",
            "--gains", Path(__file__).parents[2] / "docs" / "preview-round2.toml",
            "--trace", tmp_path / "trace.csv", "--plot", tmp_path / "plot")
    run_cli(quadcpg_bin, "experiment", "sensitivity", "--values", "hip_motor.damping", "--lhs",
            2, "--starts", 2, "--duration", 3, "--backend", "cpu", "--out", tmp_path / "sens")
    files = [env, tmp_path / "trace.csv", *sorted((tmp_path / "plot").glob("*.csv")),
             *sorted((tmp_path / "sens").glob("*.csv")), *sorted(cli_tiny.glob("*.csv"))]
    names = {f.name for f in files}
    for want in ["trace.csv", "signals.csv", "gait.csv", "ntr_force.csv", "path.csv",
                 "sensitivity.csv", "lhs.csv", "history.csv", "best.csv", "objective.csv"]:
        assert want in names, f"{want} written"
    for f in files:
        rows = _csv_rows(f)
        assert len(rows) >= 2, f"{f}: a header and rows"
        widths = {len(r) for r in rows}
        assert widths == {len(rows[0])}, f"{f}: every row as wide as its header ({widths})"
        assert len(set(rows[0])) == len(rows[0]), f"{f}: each column named once"
