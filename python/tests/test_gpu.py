"""`backend="gpu"` from Python, on whatever adapter wgpu finds (Mesa's lavapipe in CI): each
function's GPU result is the command line's `--backend gpu` result, bit for bit, and within the
parity tolerances of the CPU's; without a Vulkan driver, `ValueError` in one line."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import quadcpg
from conftest import TINY, assert_same_run_dir, run_cli, run_dir


def _adapter():
    try:
        return quadcpg.Worker(backend="gpu").adapter
    except ValueError as e:
        return e


@pytest.fixture(scope="module")
def gpu():
    """The GPU's adapter; a skip without one (QUADCPG_REQUIRE_GPU=1: a failure)."""
    a = _adapter()
    if isinstance(a, ValueError):
        if os.environ.get("QUADCPG_REQUIRE_GPU") == "1":
            pytest.fail(f"QUADCPG_REQUIRE_GPU=1 but {a}")
        pytest.skip(str(a))
    return a


def _cli_instances(binary, *args):
    out = run_cli(binary, "simulate", *args, "--json").stdout
    return json.loads(out)["instances"]


def test_simulate_on_the_gpu_is_the_command_lines_gpu_run_and_near_the_cpus(gpu, quadcpg_bin):
    args = dict(terrain="step:0.03", batch=8, duration=2.0, seed=3)
    flags = ["--terrain", "step:0.03", "--batch", 8, "--duration", 2, "--seed", 3]
    g = quadcpg.simulate(**args, backend="gpu", trace=[0, 5])
    c = quadcpg.simulate(**args, backend="cpu", trace=[0, 5])
    cli = _cli_instances(quadcpg_bin, *flags, "--backend", "gpu")
    for key in ["fell", "crossed", "success", "distance_m", "speed_mps", "period_s",
                "joule_loss_j", "t_cross_s", "time_s"]:
        want = [i[key] for i in cli]
        got = g[key]
        if got.dtype == np.float32:
            want = np.array([np.nan if w is None else w for w in want], dtype=np.float32)
            np.testing.assert_array_equal(got, want, err_msg=key)
        else:
            assert got.tolist() == want, key
    # The GPU's arithmetic differs from the CPU's in the last bits: near, not equal.
    assert g["success"].tolist() == c["success"].tolist()
    np.testing.assert_allclose(g["distance_m"], c["distance_m"], atol=2e-3)
    np.testing.assert_allclose(g["q"], c["q"], atol=2e-2)
    assert not np.array_equal(g["q"], c["q"]), "the GPU ran: its last bits differ from the CPU's"
    # The trace is the GPU's own run: its start, then every step, ending at the final state.
    t = g["trace"]
    assert t.shape == c["trace"].shape == (4001, 2, 23)
    np.testing.assert_array_equal(t[0], c["trace"][0])
    np.testing.assert_array_equal(t[-1, 0, 1:12], g["q"][0])
    np.testing.assert_array_equal(t[-1, 1, 1:12], g["q"][5])
    np.testing.assert_allclose(t[:, :, 1:12], c["trace"][:, :, 1:12], atol=2e-2)


def test_the_experiments_and_scoring_on_the_gpu_are_the_command_lines(gpu, quadcpg_bin, tmp_path):
    g = tmp_path / "g.toml"
    g.write_text("k_tsr = 7.0\n")
    py = quadcpg.evaluate(gains=str(g), episodes=24, seed=3, backend="gpu")
    cli = json.loads(run_cli(quadcpg_bin, "evaluate", "--gains", g, "--episodes", 24, "--seed", 3,
                             "--backend", "gpu", "--json").stdout)
    assert py == cli
    cpu = quadcpg.evaluate(gains=str(g), episodes=24, seed=3, backend="cpu")
    assert abs(py["success_rate"] - cpu["success_rate"]) <= 2 / 24, (py, cpu)

    env = dict(families=["step"], points=3, starts=4, duration=4.0, seed=1)
    py = quadcpg.envelope(**env, backend="gpu")
    cli = json.loads(run_cli(quadcpg_bin, "experiment", "envelope", "--family", "step",
                             "--points", 3, "--starts", 4, "--duration", 4, "--seed", 1,
                             "--backend", "gpu", "--json").stdout)
    assert py["curves"] == cli["curves"]

    e = quadcpg.episodes(episodes=12, seed=2, backend="gpu")
    c = quadcpg.episodes(episodes=12, seed=2, backend="cpu")
    assert e["family"] == c["family"]
    # A fall a few ms apart moves one episode's progress: the outcomes agree, near enough.
    assert int(np.sum(e["success"] != c["success"])) <= 1, (e["success"], c["success"])
    assert float(np.median(np.abs(e["progress"] - c["progress"]))) < 1e-3
    again = quadcpg.episodes(episodes=12, seed=2, backend="gpu")
    np.testing.assert_array_equal(e["progress"], again["progress"])


def test_a_campaign_on_a_gpu_worker_writes_the_command_lines_gpu_run_directory(gpu, quadcpg_bin, tmp_path):
    cli = tmp_path / "cli"
    run_cli(quadcpg_bin, "optimize", TINY, "--out", cli, "--backend", "gpu")
    worker = quadcpg.Worker(backend="gpu")
    assert worker.backend == "gpu" and worker.adapter == gpu
    c = quadcpg.Campaign(tmp_path / "py", campaign=TINY, adapter=worker.adapter, backend="gpu")
    while (batch := c.ask()) is not None:
        n = len(batch)
        c.tell([worker.run(batch, 0, n // 2), worker.run(batch, n // 2, n)])
    assert_same_run_dir(cli, tmp_path / "py")
    # The comparison has teeth: provenance says which backend ran.
    assert '"backend": "gpu"' in (cli / "best.provenance.json").read_text()


def test_a_batch_stepped_on_the_gpu_in_pieces_is_simulates_gpu_run(gpu):
    args = dict(terrain="step:0.03", batch=6, seed=4)
    whole = quadcpg.simulate(**args, duration=1.5, backend="gpu", trace=[2])
    b = quadcpg.Batch(**args, backend="gpu")
    assert b.backend == "gpu"
    assert quadcpg.Batch(**args).backend == "cpu"
    steps = round(1.5 / b.dt)
    first = b.step(1000, record=[2])
    b.step(steps - 1500)
    last = b.step(500, record=[2])
    # Bit for bit the one run: states, and metrics carried across the pieces.
    np.testing.assert_array_equal(b.q, whole["q"])
    np.testing.assert_array_equal(b.qd, whole["qd"])
    eps = b.episodes()
    for key in ["distance_m", "speed_mps", "joule_loss_j", "t_cross_s", "time_s", "success"]:
        np.testing.assert_array_equal(eps[key], whole[key], err_msg=key)
    np.testing.assert_array_equal(first, whole["trace"][:1001])
    np.testing.assert_array_equal(last, whole["trace"][-501:])
    # And near the CPU's batch, not equal: the GPU ran.
    c = quadcpg.Batch(**args)
    c.step(steps)
    np.testing.assert_allclose(b.q, c.q, atol=2e-2)
    assert not np.array_equal(b.q, c.q)


def test_without_a_vulkan_driver_gpu_raises_value_error_in_one_line():
    # The Vulkan loader finds no driver where its list names none.
    code = (
        "import quadcpg\n"
        "for f in (lambda: quadcpg.simulate(batch=1, duration=0.1, backend='gpu'),\n"
        "          lambda: quadcpg.Batch(batch=1, backend='gpu'),\n"
        "          lambda: quadcpg.Worker(backend='gpu')):\n"
        "    try:\n"
        "        f()\n"
        "    except ValueError as e:\n"
        "        print(str(e))\n"
    )
    env = dict(os.environ, VK_ICD_FILENAMES="/nonexistent/icd.json",
               VK_DRIVER_FILES="/nonexistent/icd.json")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 3, r.stdout + r.stderr
    for line in lines:
        assert line.startswith('backend="gpu": no GPU adapter found'), line
        assert "mesa-vulkan-drivers" in line, line


def test_a_backend_that_is_not_one_raises_value_error():
    with pytest.raises(ValueError, match='unknown backend "tpu"; expected one of cpu, gpu, auto'):
        quadcpg.simulate(batch=1, duration=0.1, backend="tpu")
    with pytest.raises(ValueError, match="expected cpu or gpu"):
        quadcpg.Campaign("/nonexistent/never", backend="auto")
