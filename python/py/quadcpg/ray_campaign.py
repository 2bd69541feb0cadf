"""A quadcpg campaign sharded over Ray actors.

    python -m quadcpg.ray_campaign [CAMPAIGN.toml] --out DIR [--resume] [--model FILE]
                                   [--address ADDR] [--workers N] [--threads-per-worker T]
                                   [--backend cpu|gpu|auto]

The driver holds the campaign (``quadcpg.Campaign``) and writes its run directory; each actor
holds the Rust engine (``quadcpg.Worker``). Every generation's work items are cut into shards,
run on the actors, gathered by index and told to the campaign in item order. What an item is
and what its outcome is depend on the campaign, its master seed and the item's indices only,
never on a worker, so the run directory is the one ``quadcpg optimize`` writes for the same
campaign, whatever the number of workers, timestamps aside. A worker that dies costs a retry of
its shard on a fresh actor; a driver that dies resumes with ``--resume`` from checkpoint.json
(written after every generation) to the same result.

Without ``--address`` it starts a local Ray instance; ``--address auto`` joins the cluster this
machine belongs to (``ray start``, ``ray up``, KubeRay, a Slurm allocation running ``ray start``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import quadcpg

EXIT_BAD_INPUT = 2


def _note(msg: str) -> None:
    print(f"quadcpg ray_campaign: {msg}", file=sys.stderr, flush=True)


def _parse(argv):
    p = argparse.ArgumentParser(
        prog="python -m quadcpg.ray_campaign",
        description="A gain-optimisation campaign sharded over Ray actors; the run directory "
        "is the one `quadcpg optimize` writes.",
    )
    p.add_argument("campaign", nargs="?", help="CAMPAIGN.toml (default: the embedded one)")
    p.add_argument("--out", required=True, help="the run directory (new, or with --resume)")
    p.add_argument("--resume", action="store_true", help="continue the campaign in --out")
    p.add_argument("--model", help="a model TOML file (default: the built-in model)")
    p.add_argument(
        "--address",
        help="Ray cluster address (auto, HOST:PORT or ray://HOST:PORT); default: a local Ray",
    )
    p.add_argument("--workers", type=int, default=2, help="actors (default 2)")
    p.add_argument(
        "--backend",
        choices=["cpu", "gpu", "auto"],
        default="cpu",
        help="each actor's engine: cpu (the reference), gpu (its first adapter) or auto "
        "(default cpu)",
    )
    p.add_argument(
        "--threads-per-worker", type=int, default=1, help="engine threads per actor (default 1)"
    )
    p.add_argument(
        "--shards-per-worker",
        type=int,
        default=2,
        help="pieces per actor per generation (default 2: a slow actor delays less)",
    )
    p.add_argument(
        "--max-retries",
        type=int,
        default=3,
        help="retries of one shard on fresh actors before giving up (default 3)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    a = p.parse_args(argv)
    for name in ("workers", "threads_per_worker", "shards_per_worker"):
        if getattr(a, name) < 1:
            p.exit(EXIT_BAD_INPUT, f"--{name.replace('_', '-')}: expected at least 1\n")
    if a.max_retries < 0:
        p.exit(EXIT_BAD_INPUT, "--max-retries: expected 0 or more\n")
    return a


def _shards(n: int, k: int):
    k = max(1, min(k, n))
    cuts = [n * i // k for i in range(k + 1)]
    return [(a, b) for a, b in zip(cuts, cuts[1:]) if b > a]


class _Pool:
    """Ray actors holding the engine; replaces any that die."""

    def __init__(self, ray, workers: int, threads: int, backend: str = "cpu"):
        self.ray = ray
        self.threads = threads
        self.backend = backend

        @ray.remote(num_cpus=threads, max_restarts=0)
        class EngineWorker:
            def __init__(self, threads, backend):
                self.worker = quadcpg.Worker(threads=threads, backend=backend)

            def adapter(self):
                return self.worker.adapter

            def backend(self):
                return self.worker.backend

            def pid(self):
                return os.getpid()

            def run(self, batch, start, stop):
                return self.worker.run(batch, start, stop)

        self.cls = EngineWorker
        self.actors = [self._new() for _ in range(workers)]
        self.replaced = 0

    def _new(self):
        return self.cls.remote(self.threads, self.backend)

    def adapters(self):
        return sorted(set(self.ray.get([a.adapter.remote() for a in self.actors])))

    def backends(self):
        return sorted(set(self.ray.get([a.backend.remote() for a in self.actors])))

    def replace(self, i: int):
        try:
            self.ray.kill(self.actors[i], no_restart=True)
        except Exception:  # already gone
            pass
        self.actors[i] = self._new()
        self.replaced += 1

    def run(self, batch, shards, max_retries: int):
        """The outcomes of every shard, each retried on a fresh actor if its actor dies."""
        from ray.exceptions import RayActorError

        ref = self.ray.put(batch)
        pending = {}
        tries = {}
        for k, (a, b) in enumerate(shards):
            i = k % len(self.actors)
            pending[self.actors[i].run.remote(ref, a, b)] = (k, i)
            tries[k] = 0
        results = [None] * len(shards)
        while pending:
            done, _ = self.ray.wait(list(pending), num_returns=1)
            for r in done:
                k, i = pending.pop(r)
                try:
                    results[k] = self.ray.get(r)
                except RayActorError as e:
                    tries[k] += 1
                    a, b = shards[k]
                    if tries[k] > max_retries:
                        raise RuntimeError(
                            f"items {a}..{b} failed on {tries[k]} workers; last: {e}"
                        ) from e
                    # The actor is dead: a fresh one takes its place and this shard (and any
                    # other shard of the dead actor still pending fails the same way and
                    # comes back here).
                    if not _alive(self.ray, self.actors[i]):
                        self.replace(i)
                    _note(
                        f"a worker died running items {a}..{b} of {batch.stage} batch "
                        f"{batch.batch}; retrying them on a fresh worker"
                    )
                    pending[self.actors[i].run.remote(ref, a, b)] = (k, i)
        return results


def _alive(ray, actor) -> bool:
    try:
        ray.get(actor.pid.remote(), timeout=30)
        return True
    except Exception:
        return False


def main(argv=None) -> int:
    a = _parse(argv)
    try:
        import ray
    except ImportError:
        print("quadcpg ray_campaign: Ray is not installed (pip install 'ray[default]')",
              file=sys.stderr)
        return 1
    # Inputs are checked before Ray starts: a bad campaign, model or directory is one line,
    # and nothing is written.
    kwargs = dict(campaign=a.campaign, model=a.model, resume=a.resume)
    try:
        quadcpg.Campaign.check(a.out, **kwargs)
    except ValueError as e:
        print(f"quadcpg: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT

    if a.address:
        ray.init(address=a.address, log_to_driver=False)
    else:
        ray.init(
            num_cpus=max(a.workers * a.threads_per_worker, os.cpu_count() or 1),
            include_dashboard=False,
            log_to_driver=False,
        )
    try:
        pool = _Pool(ray, a.workers, a.threads_per_worker, a.backend)
        try:
            adapter = "; ".join(pool.adapters())
        except Exception as e:  # an actor's engine did not start (no GPU adapter, say)
            why = [line for line in str(e).splitlines() if "Error:" in line or "rror" in line]
            print(f"quadcpg: --backend {a.backend}: a worker could not start its engine: "
                  f"{(why or [str(e)])[-1].strip()}", file=sys.stderr)
            return EXIT_BAD_INPUT
        backends = pool.backends()
        if len(backends) != 1:
            print(f"quadcpg: --backend {a.backend}: the workers chose different backends "
                  f"({', '.join(backends)}); name one", file=sys.stderr)
            return EXIT_BAD_INPUT
        try:
            campaign = quadcpg.Campaign(a.out, adapter=adapter, backend=backends[0], **kwargs)
        except ValueError as e:
            print(f"quadcpg: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
        started = time.monotonic()
        start_episodes = campaign.episodes
        generations = 0
        _note(
            f"campaign into {a.out} on {a.workers} Ray workers ({adapter}); "
            f"{campaign.planned_episodes} episodes planned"
        )
        while True:
            batch = campaign.ask()
            if batch is None:
                break
            shards = _shards(len(batch), a.workers * a.shards_per_worker)
            parts = pool.run(batch, shards, a.max_retries)
            stage, number, episodes = campaign.tell(parts)
            generations += 1
            _note(f"{stage} batch {number}: {episodes} episodes; {campaign.episodes} in all")
        wall = time.monotonic() - started
        ran = campaign.episodes - start_episodes
        summary = {
            "out": str(campaign.out),
            "stage": campaign.stage,
            "finished": campaign.done,
            "workers": a.workers,
            "threads_per_worker": a.threads_per_worker,
            "batches": generations,
            "episodes": ran,
            "wall_s": wall,
            "episodes_per_s": ran / wall if wall > 0 else None,
            "workers_replaced": pool.replaced,
            "held_out": campaign.tested(),
        }
        if a.json:
            print(json.dumps(summary, indent=2))
        else:
            print(
                f"campaign done in {wall:.1f} s on {a.workers} Ray workers: {ran} episodes "
                f"({summary['episodes_per_s'] or 0:.0f}/s), {pool.replaced} workers replaced"
            )
            for t in summary["held_out"]:
                s = t["score"]
                print(
                    f"  {t['label']:<14} {s['successes']:>4}/{s['episodes']:<4} success = "
                    f"{100 * s['success_rate']:5.1f}%  Wilson 95% [{t['ci95'][0]:.3f}, "
                    f"{t['ci95'][1]:.3f}]"
                )
            print(f"tuned table: {os.path.join(a.out, 'best.toml')}")
        return 0
    finally:
        ray.shutdown()


if __name__ == "__main__":
    sys.exit(main())
