"""quadcpg from Python: the Kimura-Fukuoka-Konaga CPG quadruped, batched.

- ``Batch`` / ``simulate``: step a batch of instances; state, metrics and trajectories as numpy
  arrays (the same starts, set-ups and results as ``quadcpg simulate``).
- ``evaluate``: a gain table's held-out success rate beside Table 1's (``quadcpg evaluate``).
- ``envelope``: each table's success against the severity of each disturbance, and its edges
  (``quadcpg experiment envelope``).
- ``ablation``: the reflex ablation of the paper's §4 (``quadcpg experiment ablation``).
- ``sensitivity``: how wide the basin of walking is in each model value the paper does not state
  (``quadcpg experiment sensitivity``).
- ``section3``: the paper's Section 3 experiments, Figs. 4-6 (``quadcpg experiment entrainment |
  leg-length | cpg-period``).
- ``episodes``: per-episode outcomes of gain tables on a campaign's scenario distribution, as
  numpy arrays (for one's own optimiser).
- ``Campaign``: a gain-optimisation campaign in ask/tell form, writing the same run directory as
  ``quadcpg optimize``; ``Worker`` runs a ``WorkBatch``'s items, in any pieces, anywhere, and
  returns ``Outcomes`` to tell.
- ``quadcpg.ray_campaign``: the same campaign sharded over Ray actors
  (``python -m quadcpg.ray_campaign CAMPAIGN.toml --out DIR``).

Bad input raises ``ValueError`` with the command line's one-line message.
"""

from ._quadcpg import (
    COORDINATES,
    DEFAULT_CAMPAIGN,
    GIT_DIRTY,
    GIT_REVISION,
    PRESETS,
    REFLEX_ALL,
    VERSION,
    Batch,
    Campaign,
    Outcomes,
    Worker,
    WorkBatch,
    ablation,
    envelope,
    episodes,
    evaluate,
    section3,
    sensitivity,
    simulate,
)

__version__ = VERSION

__all__ = [
    "COORDINATES",
    "DEFAULT_CAMPAIGN",
    "GIT_DIRTY",
    "GIT_REVISION",
    "PRESETS",
    "REFLEX_ALL",
    "VERSION",
    "Batch",
    "Campaign",
    "Outcomes",
    "Worker",
    "WorkBatch",
    "ablation",
    "envelope",
    "episodes",
    "evaluate",
    "run_campaign",
    "section3",
    "sensitivity",
    "simulate",
]


def run_campaign(campaign, worker=None, shards=1):
    """Drives ``campaign`` (a ``Campaign``) to the end from Python: ask, run each batch on
    ``worker`` in ``shards`` pieces, tell. The loop a user's own scheduler replaces; the run
    directory is the same as ``Campaign.run()``'s and ``quadcpg optimize``'s."""
    worker = worker if worker is not None else Worker()
    while True:
        batch = campaign.ask()
        if batch is None:
            return campaign
        n = len(batch)
        cuts = [n * k // shards for k in range(shards + 1)]
        parts = [worker.run(batch, a, b) for a, b in zip(cuts, cuts[1:])]
        campaign.tell(parts)
