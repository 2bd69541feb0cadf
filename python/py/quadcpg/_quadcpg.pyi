"""Type stubs of quadcpg's native module."""

import os
from typing import Any, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, "os.PathLike[str]"]
GainsArg = Union[None, PathLike, dict[str, float]]
ModelArg = Union[None, PathLike, dict[str, Any]]
# "cpu": the rayon CPU backend, the reference; "gpu": the WGSL backend on the first adapter
# (ValueError naming the driver when there is none); "auto": a hardware GPU, else the CPU.
Backend = Literal["cpu", "gpu", "auto"]

COORDINATES: list[str]
REFLEX_ALL: int
DEFAULT_CAMPAIGN: str
#: The embedded campaigns by name (`quadcpg optimize --preset NAME`; the default is "frontier-preview-round2").
PRESETS: dict[str, str]
VERSION: str
GIT_REVISION: str
GIT_DIRTY: Optional[bool]

class Batch:
    """A batch of instances on one model, stepped in place (GIL released).

    Instance i starts as in ``quadcpg simulate --seed SEED`` on the terrain SPEC."""

    def __init__(
        self,
        terrain: str = "flat",
        batch: int = 1,
        seed: int = 0,
        gains: GainsArg = None,
        model: ModelArg = None,
        reflexes: str = "all",
        controller: str = "cpg",
        fix_base: bool = False,
        threads: Optional[int] = None,
        simd: str = "auto",
        push: Optional[str] = None,
        friction: Optional[float] = None,
        payload: Optional[float] = None,
        knee_falls: bool = True,
        backend: Backend = "cpu",
    ) -> None:
        """``push`` is ``simulate --push DV[@T]`` (Δv in m/s, T drawn per instance from [2, 3] s
        when left out), ``friction`` the ground's μ, ``payload`` kg at the trunk's centre;
        ``knee_falls=False`` is ``--knees-allowed`` (only the trunk touching is a fall).
        ``backend="gpu"`` steps the batch on the GPU (each ``step`` from where it stands; the
        same as one run of all the steps); ``"auto"`` a hardware GPU where there is one."""
    def __len__(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def backend(self) -> str:
        """``cpu`` or ``gpu``: which device steps the batch."""
    def step(
        self, steps: int = 1, record: Optional[Sequence[int]] = None
    ) -> Optional[npt.NDArray[np.float32]]:
        """Steps every instance ``steps`` times; with ``record``, returns their trajectory
        ``(steps + 1, len(record), 23)``: time, q (11), qd (11)."""
    @property
    def q(self) -> npt.NDArray[np.float32]: ...
    @property
    def qd(self) -> npt.NDArray[np.float32]: ...
    @property
    def time(self) -> npt.NDArray[np.float32]: ...
    @property
    def status(self) -> npt.NDArray[np.uint32]: ...
    @property
    def frozen(self) -> npt.NDArray[np.bool_]: ...
    @property
    def terrain(self) -> list[str]: ...
    def episodes(self) -> dict[str, npt.NDArray[Any]]:
        """Per-instance outcome and metrics (``quadcpg simulate --json`` keys; NaN for null)."""

def simulate(
    terrain: str = "flat",
    batch: int = 1,
    duration: float = 20.0,
    seed: int = 0,
    gains: GainsArg = None,
    model: ModelArg = None,
    reflexes: str = "all",
    controller: str = "cpg",
    fix_base: bool = False,
    threads: Optional[int] = None,
    simd: str = "auto",
    trace: Optional[Sequence[int]] = None,
    push: Optional[str] = None,
    friction: Optional[float] = None,
    payload: Optional[float] = None,
    knee_falls: bool = True,
    backend: Backend = "cpu",
) -> dict[str, Any]:
    """A batch run for ``duration`` s: ``Batch.episodes()`` plus q, qd, status, terrain, steps,
    dt_s, and ``trace`` when asked."""

def envelope(
    tables: Optional[dict[str, GainsArg]] = None,
    model: ModelArg = None,
    families: Optional[Sequence[str]] = None,
    points: int = 6,
    starts: int = 64,
    duration: float = 20.0,
    seed: int = 0,
    threads: Optional[int] = None,
    simd: str = "auto",
    knee_falls: bool = True,
    backend: Backend = "cpu",
    extend: bool = True,
) -> dict[str, Any]:
    """``quadcpg experiment envelope --json`` (its ``curves``, ``starts``, ``duration_s``,
    ``seed``, ``episodes``) as a dict: Table 1 and each labelled table of ``tables``;
    ``knee_falls=False`` is ``--knees-allowed``; ``extend=False`` is ``--fixed-grid`` (a grid
    still holding at its end is otherwise widened to the edge or the family's limit)."""

def ablation(
    terrains: Optional[Sequence[str]] = None,
    reflex_sets: Optional[Sequence[str]] = None,
    gains: GainsArg = None,
    model: ModelArg = None,
    starts: int = 16,
    duration: float = 20.0,
    seed: int = 0,
    threads: Optional[int] = None,
    simd: str = "auto",
    knee_falls: bool = True,
    backend: Backend = "cpu",
) -> dict[str, Any]:
    """``quadcpg experiment ablation --json`` less ``backend`` and ``adapter``, as a dict: each
    reflex set of ``reflex_sets`` on each terrain of ``terrains`` (the paper's when None)."""

def sensitivity(
    gains: GainsArg = None,
    model: ModelArg = None,
    values: Optional[str] = None,
    span: float = 0.3,
    lhs: int = 32,
    starts: int = 16,
    duration: float = 20.0,
    seed: int = 0,
    threads: Optional[int] = None,
    simd: str = "auto",
    knee_falls: bool = True,
    backend: Backend = "cpu",
) -> dict[str, Any]:
    """``quadcpg experiment sensitivity --json`` less its ``files``, as a dict: each of
    ``values`` (a comma list; all when None) scaled alone over ±``span``, and ``lhs`` Latin
    hypercube samples of all at once."""

def section3(
    name: str,
    gains: GainsArg = None,
    model: ModelArg = None,
    starts: int = 16,
    duration: float = 20.0,
    threads: Optional[int] = None,
    simd: str = "auto",
    backend: Backend = "cpu",
) -> dict[str, Any]:
    """``quadcpg experiment NAME --json`` for ``name`` in entrainment, leg-length, cpg-period
    (the paper's Figs. 4-6, the tonic stretch reflex alone), as a dict; ``files`` maps each file
    the command writes (the CSV, the SVGs, ``summary.md``) to its contents, and ``summary`` is
    the Markdown summary."""

def evaluate(
    gains: GainsArg = None,
    model: ModelArg = None,
    campaign: Optional[PathLike] = None,
    campaign_toml: Optional[str] = None,
    episodes: int = 2000,
    seed: int = 0,
    table1: bool = True,
    min_success: Optional[float] = None,
    threads: Optional[int] = None,
    simd: str = "auto",
    backend: Backend = "cpu",
) -> dict[str, Any]:
    """``quadcpg evaluate --json`` as a dict."""

def episodes(
    gains: Union[GainsArg, Sequence[GainsArg]] = None,
    model: ModelArg = None,
    campaign: Optional[PathLike] = None,
    campaign_toml: Optional[str] = None,
    episodes: int = 100,
    seed: int = 0,
    split: str = "heldout",
    generation: int = 0,
    threads: Optional[int] = None,
    simd: str = "auto",
    backend: Backend = "cpu",
) -> dict[str, Any]:
    """Per-episode outcomes, arrays of shape (tables, episodes), of each table on the same
    scenarios of the campaign's distribution (split: search, validation, test or heldout), with
    each scenario's family and difficulty and each table's objective score and success rate."""

class WorkBatch:
    """One batch of a campaign's work; item k is candidate k // scenarios on scenario
    k % scenarios. Picklable."""

    def __len__(self) -> int: ...
    @property
    def stage(self) -> str: ...
    @property
    def batch(self) -> int: ...
    @property
    def candidates(self) -> int: ...
    @property
    def scenarios(self) -> int: ...
    def gains(self) -> list[list[tuple[str, float]]]: ...
    def item(self, k: int) -> tuple[int, int]: ...
    def to_json(self) -> str: ...
    @staticmethod
    def from_json(text: str) -> "WorkBatch": ...

class Outcomes:
    """Outcomes of items ``start .. start + len``. Picklable."""

    def __len__(self) -> int: ...
    @property
    def start(self) -> int: ...
    def arrays(self) -> dict[str, npt.NDArray[Any]]: ...
    def to_json(self) -> str: ...
    @staticmethod
    def from_json(text: str) -> "Outcomes": ...

class Worker:
    """The engine on this process: the CPU backend (SIMD lanes), or ``backend="gpu"``."""

    def __init__(
        self, threads: Optional[int] = None, simd: str = "auto", backend: Backend = "cpu"
    ) -> None: ...
    @property
    def adapter(self) -> str: ...
    @property
    def backend(self) -> Literal["cpu", "gpu"]: ...
    def run(self, batch: WorkBatch, start: int = 0, stop: Optional[int] = None) -> Outcomes: ...

class Campaign:
    """A campaign in ask/tell form writing the run directory of ``quadcpg optimize``.

    It holds the directory's lock (``run.lock``) from the start until it is done or dropped: a
    second writer (another ``Campaign`` on it, in this process or another, or ``quadcpg
    optimize``) raises ``ValueError`` naming the holder's process id."""

    def __init__(
        self,
        out: PathLike,
        campaign: Optional[PathLike] = None,
        campaign_toml: Optional[str] = None,
        model: ModelArg = None,
        resume: bool = False,
        adapter: Optional[str] = None,
        backend: Literal["cpu", "gpu"] = "cpu",
    ) -> None: ...
    @staticmethod
    def check(
        out: PathLike,
        campaign: Optional[PathLike] = None,
        campaign_toml: Optional[str] = None,
        model: ModelArg = None,
        resume: bool = False,
    ) -> None:
        """Raises as ``Campaign(...)`` would, writing nothing."""
    def ask(self) -> Optional[WorkBatch]: ...
    def tell(self, results: Union[Outcomes, list[Outcomes]]) -> tuple[str, int, int]: ...
    def run(self, worker: Optional[Worker] = None) -> None: ...
    def finish(self) -> None: ...
    @property
    def done(self) -> bool: ...
    @property
    def stage(self) -> str: ...
    @property
    def episodes(self) -> int: ...
    @property
    def planned_episodes(self) -> int: ...
    @property
    def out(self) -> str: ...
    def best_gains(self) -> Optional[list[tuple[str, float]]]: ...
    def best_toml(self) -> Optional[str]: ...
    def tested(self) -> list[dict[str, Any]]: ...
    def checkpoint_text(self) -> str: ...
