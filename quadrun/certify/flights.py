"""Subset simulation on real flights: the problem the engine calls, and what a worker does.

The engine (:mod:`quadrun.certify.subset`) asks for level-0 samples
(``evaluate_roots``) and for Markov chains (``evaluate_chains``); here both
become tasks on the sweep executors (local processes or Dask;
:mod:`quadrun.sweep.executors`), flown by :func:`fly_task` in the worker.

What travels to a worker (measured in docs/certify.md):

- level-0 sample i: only ``i``. The worker draws its z from the seed
  (:func:`root_seed`), exactly as the parent would, and as a sweep of the
  same spec would for replicate i.
- a chain: its seed state z (``dim`` float64 values, 370 kB for a 77 s
  Dryden flight), the threshold, the proposal scale and the number of
  moves. The worker makes every candidate from keyed noise
  (:func:`~quadrun.certify.mcmc.proposal_noise`), flies it, accepts or
  rejects it, and returns one small record per flight (g, metric, status,
  z hash): z vectors never come back. The parent rebuilds the states it
  needs (the next level's seeds) from their recipes.

A flight that raises is recorded ``failed`` with its message and g = +inf
(it counts as in the event, the conservative reading); it is never
dropped. A task that cannot finish at all (its worker process died on
every retry, or Dask gave up on it) stops the run: finished levels stay in
the folder and ``--resume`` flies the interrupted level again.

Testing aid (parent environment, passed to the workers; never in production):
``QUADRUN_CERTIFY_TEST_FAIL="L:C:S,..."`` makes those flights raise
(level 0: ``0:-1:i``); ``QUADRUN_CERTIFY_TEST_DELAY=0.1`` sleeps before each flight.
"""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from quadrun.certify.subset import ChainTask, Outcome, run_chain
from quadrun.errors import QuadrunError
from quadrun.sweep.worker import Batch, RunTask

RUNNER = "quadrun.certify.flights:fly_task"
ROOTS_PER_BATCH_MAX = 32


def root_seed(seed: int, index: int) -> tuple[int, np.random.Generator]:
    """(sim.seed, generator of the random parameters) of level-0 sample ``index``.

    The sweep's replicate seeds with ``sweep.seed = seed`` and common seeds,
    so level 0 is the Monte Carlo sweep of the same spec.
    """
    from quadrun.sweep.expand import replicate_seed

    return replicate_seed(int(seed), int(index), None)


@dataclass
class CertifyTask(RunTask):
    """A task for :func:`fly_task`: one level-0 sample, or one Markov chain."""

    kind: str = "root"  # root | chain
    spec_key: str = ""
    seed: int = 0
    level: int = 0
    chain: int = -1
    threshold: float = math.nan
    sigma: float = math.nan
    moves: int = 0
    z0: bytes = b""


def hooks_from_env(environ=None) -> dict[str, Any]:
    env = os.environ if environ is None else environ
    hooks: dict[str, Any] = {}
    fail = env.get("QUADRUN_CERTIFY_TEST_FAIL", "").strip()
    if fail:
        hooks["fail"] = sorted({tuple(int(v) for v in k.split(":")) for k in fail.split(",") if k.strip()})
    delay = env.get("QUADRUN_CERTIFY_TEST_DELAY", "").strip()
    if delay:
        hooks["delay"] = float(delay)
    return hooks


# --------------------------------------------------------------------------- worker side
_CONTEXT: dict[str, tuple] = {}


def flight_spec(spec):
    """The spec a certify flight flies: ``spec`` with ``output.timeseries: summary``.

    The event is read off the summary, which the loop builds from its own
    metrics whatever the output mode (the same values), so a flight keeps no
    record; the flights nearest the event are re-flown with the spec's own
    output (:func:`quadrun.certify.run.nearest_flights`).
    """
    return spec.model_copy(update={"output": spec.output.model_copy(update={"timeseries": "summary"})})


def _context(run_base: dict, key: str):
    """(spec, layout, event) of a certify spec, built once per worker process."""
    hit = _CONTEXT.get(key)
    if hit is None:
        from quadrun.certify.events import Event
        from quadrun.certify.layout import z_layout
        from quadrun.spec.loader import validate_spec

        spec = validate_spec(run_base, "certify")
        hit = (flight_spec(spec), z_layout(spec), Event.from_spec(spec.certify.event, spec.path))
        _CONTEXT.clear()
        _CONTEXT[key] = hit
    return hit


def fly_one(spec, layout, event, z: np.ndarray, key: tuple, hooks: Optional[dict] = None) -> Outcome:
    """Fly the flight of input vector ``z``; never raises for the flight's own errors."""
    from quadrun.certify.layout import z_hash
    from quadrun.sim.run import simulate
    from quadrun.sweep.worker import _one_line

    zh = z_hash(z)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        if hooks:
            if hooks.get("delay"):
                time.sleep(float(hooks["delay"]))
            if key in {tuple(k) for k in hooks.get("fail", ())}:
                raise RuntimeError(f"forced failure of flight {key} (QUADRUN_CERTIFY_TEST_FAIL)")
        result = simulate(spec, z=z, run_id=zh[:12])
        g, value = event.evaluate(result)
        s = result.summary
        return Outcome(g=float(g), status=result.status, message=str(s.get("message", "")), z_hash=zh,
                       metric=float(value), wall_s=float(s["wall_time_s"]),
                       extra={"cpu_s": time.process_time() - c0, "sim_time_s": float(s["sim_time_s"])})
    except Exception as exc:  # the flight's own failure: recorded, counted in the event
        return Outcome(g=math.inf, status="failed", message=_one_line(exc), z_hash=zh, metric=math.nan,
                       wall_s=time.perf_counter() - t0)


def fly_task(run_base: dict, task: CertifyTask, hooks: Optional[dict] = None) -> dict[str, Any]:
    """A worker's task (``Batch.runner``): one level-0 flight, or one whole Markov chain."""
    t0, c0 = time.perf_counter(), time.process_time()
    out: dict[str, Any] = {"index": task.index, "run_id": task.run_id, "attempt": task.attempt,
                           "worker": f"{socket.gethostname()}:{os.getpid()}", "status": "ok", "message": ""}
    try:
        spec, layout, event = _context(run_base, task.spec_key)
        if task.kind == "root":
            i = int(task.chain)
            z = layout.from_seed(*root_seed(task.seed, i))
            outcomes = [fly_one(spec, layout, event, z, (0, -1, i), hooks)]
        else:
            z0 = np.frombuffer(task.z0, dtype=np.float64)
            ct = ChainTask(task.level, task.chain, -1, task.threshold, task.sigma, task.moves, task.seed)
            step = iter(range(1, task.moves + 1))
            outcomes = run_chain(ct, z0, lambda z: fly_one(spec, layout, event, z,
                                                           (task.level, task.chain, next(step)), hooks))
        out["outcomes"] = outcomes
    except Exception as exc:  # the task as a whole (bad spec on this worker, ...): the run stops
        from quadrun.sweep.worker import _one_line

        out["status"] = "failed"
        out["message"] = _one_line(exc)
    out["wall_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.process_time() - c0
    return out


# --------------------------------------------------------------------------- parent side
class Stopped(Exception):
    """The run was asked to stop (SIGINT / SIGTERM) while a level was flying."""


class _Collect:
    """Executor sink: gathers one outcome per task."""

    def __init__(self, n_tasks: int, progress, stop):
        self.outcomes: dict[int, dict] = {}
        self.n_tasks = n_tasks
        self.progress = progress
        self.stop = stop

    def should_stop(self) -> bool:
        return bool(self.stop())

    def event(self, message: str) -> None:
        if self.progress is not None:
            self.progress.log(f"certify: {message}")

    def tick(self) -> None:
        if self.progress is not None:
            self.progress.tick()

    def result(self, outcome: dict) -> None:
        self.outcomes[int(outcome["index"])] = outcome
        if self.progress is not None:
            outs = outcome.get("outcomes") or []
            self.progress.advance(outs)


class FlightProblem:
    """The engine's problem for real flights (see the module docstring)."""

    def __init__(self, spec, layout, event, executor, *, progress=None, stop=lambda: False,
                 hooks: Optional[dict] = None):
        from quadrun.results.ids import spec_hash
        from quadrun.spec.loader import spec_to_dict

        self.spec = spec
        self.layout = layout
        self.event = event
        self.dim = layout.dim
        self.executor = executor
        self.progress = progress
        self.stop = stop
        self.hooks = hooks or {}
        self.run_base = spec_to_dict(spec)
        self.spec_key = spec_hash(spec)
        self.seed = int(spec.certify.seed)
        self._ids = 0
        self.tasks_sent = 0
        self.bytes_sent = 0  # z bytes shipped to workers
        self.flight_cpu_s = 0.0  # CPU of the flights themselves (simulate), as the workers measured it

    def root_z(self, index: int) -> np.ndarray:
        return self.layout.from_seed(*root_seed(self.seed, index))

    def _run(self, tasks: list[CertifyTask], per_batch: int) -> list[dict]:
        batches = []
        for k in range(0, len(tasks), per_batch):
            batches.append(Batch(self._ids, self.run_base, tasks[k:k + per_batch], self.hooks, runner=RUNNER))
            self._ids += 1
        sink = _Collect(len(tasks), self.progress, self.stop)
        self.tasks_sent += len(tasks)
        self.bytes_sent += sum(len(t.z0) for t in tasks)
        finished = self.executor.run(batches, sink)
        if not finished:
            raise Stopped()
        outs = []
        for t in tasks:
            o = sink.outcomes.get(t.index)
            if o is None or o.get("status") == "failed" or "outcomes" not in o:
                why = (o or {}).get("message", "no outcome came back")
                raise QuadrunError(f"certify: task {t.run_id} could not be flown ({why}); the finished levels are "
                                   "kept: complete the run with --resume")
            outs.append(o)
            self.flight_cpu_s += sum(x.extra.get("cpu_s", 0.0) for x in o["outcomes"])
        return outs

    def stats(self) -> dict:
        return {"tasks_sent": self.tasks_sent, "bytes_sent": self.bytes_sent, "flight_cpu_s": self.flight_cpu_s}

    def evaluate_roots(self, indices: Sequence[int]) -> list[Outcome]:
        tasks = [CertifyTask(index=k, run_id=f"root-{i}", overrides=(), kind="root", spec_key=self.spec_key,
                             seed=self.seed, chain=int(i)) for k, i in enumerate(indices)]
        slots = max(1, getattr(self.executor, "slots", 1))
        per = max(1, min(ROOTS_PER_BATCH_MAX, len(tasks) // (8 * slots)))
        return [o["outcomes"][0] for o in self._run(tasks, per)]

    def evaluate_chains(self, level: int, tasks: Sequence[ChainTask]) -> list[list[Outcome]]:
        ct = [CertifyTask(index=k, run_id=f"level-{level}-chain-{t.chain}", overrides=(), kind="chain",
                          spec_key=self.spec_key, seed=self.seed, level=level, chain=t.chain, threshold=t.threshold,
                          sigma=t.sigma, moves=t.moves, z0=np.ascontiguousarray(t.z0, dtype=np.float64).tobytes())
              for k, t in enumerate(tasks)]
        return [o["outcomes"] for o in self._run(ct, 1)]


__all__ = ["FlightProblem", "fly_task", "fly_one", "root_seed", "CertifyTask", "Stopped", "hooks_from_env"]
