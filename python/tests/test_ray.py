"""Ray scale-out on a local cluster (`ray start --head` on loopback): the run directory of 1 and 3
workers, and of 3 workers one of which is killed mid-run, is the single-process CLI's."""

import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import REPO, TINY, assert_same_run_dir, ray_available

pytestmark = pytest.mark.skipif(
    not ray_available() and os.environ.get("QUADCPG_REQUIRE_RAY") != "1",
    reason="Ray is not installed (pip install 'ray[default]'); QUADCPG_REQUIRE_RAY=1 makes this fail",
)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A local Ray head with room for 4 one-CPU workers; stopped afterwards. Ray 2.5x turns token
    authentication on by default: the cluster gets a fresh token of its own through
    RAY_AUTH_TOKEN, which the drivers started here inherit (older Rays ignore it)."""
    port = _free_port()
    previous = os.environ.get("RAY_AUTH_TOKEN")
    os.environ["RAY_AUTH_TOKEN"] = secrets.token_hex(32)
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    start = [
        "ray", "start", "--head", f"--port={port}", "--node-ip-address=127.0.0.1",
        "--num-cpus=4", "--include-dashboard=false", "--disable-usage-stats",
    ]
    r = subprocess.run(start, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    try:
        yield f"127.0.0.1:{port}"
    finally:
        subprocess.run(["ray", "stop", "--force"], capture_output=True, env=env)
        if previous is None:
            os.environ.pop("RAY_AUTH_TOKEN", None)
        else:
            os.environ["RAY_AUTH_TOKEN"] = previous


def _driver(address, out, workers, *extra):
    return [
        sys.executable, "-m", "quadcpg.ray_campaign", str(TINY), "--out", str(out),
        "--address", address, "--workers", str(workers), "--threads-per-worker", "1", *extra,
    ]


@pytest.mark.parametrize("workers", [1, 3])
def test_ray_workers_write_the_single_process_run_directory(cluster, cli_tiny, tmp_path, workers):
    out = tmp_path / f"ray{workers}"
    r = subprocess.run(_driver(cluster, out, workers, "--json"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["finished"] and summary["workers"] == workers
    assert summary["workers_replaced"] == 0
    assert_same_run_dir(cli_tiny, out)


def test_ray_workers_on_the_gpu_write_the_command_lines_gpu_run_directory(cluster, quadcpg_bin, tmp_path):
    import quadcpg

    try:
        quadcpg.Worker(backend="gpu")
    except ValueError as e:
        if os.environ.get("QUADCPG_REQUIRE_GPU") == "1":
            pytest.fail(f"QUADCPG_REQUIRE_GPU=1 but {e}")
        pytest.skip(str(e))
    from conftest import run_cli

    cli = tmp_path / "cli"
    run_cli(quadcpg_bin, "optimize", TINY, "--out", cli, "--backend", "gpu")
    out = tmp_path / "ray-gpu"
    r = subprocess.run(_driver(cluster, out, 3, "--backend", "gpu", "--json"),
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["finished"]
    assert_same_run_dir(cli, out)


def _first_generation_told(out):
    """Whether the run directory's checkpoint holds at least one told CMA-ES generation."""
    ck = out / "checkpoint.json"
    return ck.exists() and json.loads(ck.read_text())["state"]["solvers"]["cma"]["cma_batches"] >= 1


def _worker_pids():
    r = subprocess.run(["pgrep", "-f", "ray::EngineWorker"], capture_output=True, text=True)
    return [int(p) for p in r.stdout.split()]


def test_a_worker_killed_mid_run_costs_a_retry_not_a_different_result(cluster, cli_tiny, tmp_path):
    out = tmp_path / "killed"
    p = subprocess.Popen(_driver(cluster, out, 3), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    # Once the first generation is told, SIGKILL one of the three workers' processes.
    deadline = time.monotonic() + 120
    killed = None
    while killed is None and time.monotonic() < deadline and p.poll() is None:
        pids = _worker_pids()
        if len(pids) >= 3 and _first_generation_told(out):
            killed = pids[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    stdout, stderr = p.communicate(timeout=300)
    assert killed is not None, f"no worker to kill before the driver ended: {stderr}"
    assert p.returncode == 0, stderr
    assert "a worker died" in stderr, stderr
    assert "1 workers replaced" in stdout, stdout
    assert_same_run_dir(cli_tiny, out)


def test_a_ray_driver_killed_with_sigkill_resumes_to_the_same_result(cluster, cli_tiny, tmp_path):
    out = tmp_path / "driver-killed"
    p = subprocess.Popen(_driver(cluster, out, 3), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    killed = False
    while time.monotonic() < deadline and p.poll() is None:
        if _first_generation_told(out):
            p.send_signal(signal.SIGKILL)
            killed = True
            break
        time.sleep(0.01)
    p.communicate(timeout=60)
    assert killed, "the driver ended before it could be killed"
    state = json.loads((out / "checkpoint.json").read_text())["state"]
    assert state["stage"] != "done" and not (out / "best.toml").exists()
    r = subprocess.run(_driver(cluster, out, 3, "--resume", "--json"), capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["finished"]
    assert_same_run_dir(cli_tiny, out, resumed=True)
