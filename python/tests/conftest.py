"""Shared helpers of the Python package's tests: the `quadcpg` binary they compare with, and
run directories compared file by file with only their timestamps (and, after a resume, its
provenance entry) set aside."""

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
TINY = HERE / "data" / "tiny.toml"
TIMESTAMP = re.compile(r"\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}Z")


def _required(name):
    return os.environ.get(name) == "1"


@pytest.fixture(scope="session")
def quadcpg_bin():
    """The command line to compare with: $QUADCPG_BIN, else the workspace's build."""
    given = os.environ.get("QUADCPG_BIN")
    candidates = [given] if given else [
        REPO / "target" / "release" / "quadcpg",
        REPO / "target" / "debug" / "quadcpg",
    ]
    for c in candidates:
        if c and Path(c).is_file():
            return str(c)
    msg = f"no quadcpg binary (tried {', '.join(map(str, candidates))}); build it or set QUADCPG_BIN"
    if _required("QUADCPG_REQUIRE_PYTHON"):
        pytest.fail(msg)
    pytest.skip(msg)


def run_cli(binary, *args, check=True):
    r = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"quadcpg {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}")
    return r


def _without_resumes(obj):
    """A checkpoint's state with its provenance's resume entries set aside."""
    if isinstance(obj, dict):
        return {k: ([] if k == "resumes" else _without_resumes(v)) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_without_resumes(v) for v in obj]
    return obj


def run_dir(path, resumed=False):
    """Every file of a run directory as text, timestamps replaced; the checkpoint's checksum
    (which covers the timestamps) dropped; with `resumed`, resume entries set aside."""
    files = {}
    for p in sorted(Path(path).rglob("*")):
        if not p.is_file():
            continue
        text = p.read_text()
        if p.name == "checkpoint.json":
            obj = json.loads(text)
            obj.pop("checksum")
            if resumed:
                obj = _without_resumes(obj)
            text = json.dumps(obj, sort_keys=True, indent=1)
        elif resumed and p.name == "best.provenance.json":
            text = json.dumps(_without_resumes(json.loads(text)), sort_keys=True, indent=1)
        if resumed:
            text = "\n".join(
                line for line in text.splitlines() if "resumed_at" not in line and "resume" not in line.lower()
            )
        files[str(p.relative_to(path))] = TIMESTAMP.sub("<time>", text)
    return files


def assert_same_run_dir(a, b, resumed=False):
    fa, fb = run_dir(a, resumed), run_dir(b, resumed)
    assert sorted(fa) == sorted(fb), f"{a} and {b} hold different files"
    for name in fa:
        assert fa[name] == fb[name], f"{name} differs between {a} and {b}"


@pytest.fixture(scope="session")
def cli_tiny(tmp_path_factory, quadcpg_bin):
    """`quadcpg optimize` of the tiny campaign on one CPU thread: the reference run directory."""
    import quadcpg

    out = tmp_path_factory.mktemp("cli") / "run"
    run_cli(quadcpg_bin, "optimize", TINY, "--out", out, "--backend", "cpu", "--threads", "1")
    prov = json.loads((out / "checkpoint.json").read_text())["state"]["provenance"]
    built = (quadcpg.GIT_REVISION, quadcpg.GIT_DIRTY)
    if (prov["git_revision"], prov["git_dirty"]) != built:
        pytest.fail(
            f"the installed quadcpg package was built from git {built[0]} (dirty: {built[1]}) "
            f"but {binary_name(quadcpg_bin)} from {prov['git_revision']} (dirty: "
            f"{prov['git_dirty']}); run directories record the build, so they cannot match: "
            "pip install ./python again (or rebuild the binary)"
        )
    return out


def binary_name(path):
    return Path(path).name


def ray_available():
    return shutil.which("ray") is not None
