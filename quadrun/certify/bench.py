"""``quadrun bench --certify``: what subset simulation adds to the flights it flies.

A certify run of the paper's straight path (77 s) in Dryden turbulence
(the paper's W20 = 3.4 m/s, 46 200 standard normals per flight), N = 1000
flights per level (``certify.samples_per_level``'s default: what a run
pays; a run's fixed costs, the curve, checkpoints and the nearest flights
re-flown, weigh ten times more at N = 100), p0 = 0.1, three levels (2800
flights), flown on a local
pool of 1 worker and of 2 workers, once with the radial-inflow rotor (the
paper's model) and once with the static one (the cheapest flight, where
fixed costs weigh most). Pools are started and warmed up first (not
counted). Reported (``--json`` for all fields):

- ``flight_s``: the flights' own wall time, as ``quadrun.simulate`` flies
  them (``wall_time_s`` of each flight: inputs to noise, set-up, the
  kernel, the summary), summed;
- ``bare_flight_s``: the same number of bare flights, i.e. the spec flown
  by ``quadrun.simulate`` from its seed, as a sweep worker flies it (40
  flights in a fresh process after a warm-up, run ids given: their mean
  ``wall_time_s`` times the flights);
  such a flight draws its white noise from the seed inside ``simulate``,
  while a certify flight gets it as z, drawn before (level 0) or made by the
  proposal (chains) outside its ``wall_time_s``;
- ``overhead_fraction`` = (wall(1 worker) - bare_flight_s) / bare_flight_s:
  what certify adds to flying the bare flights, target <= 0.10;
- ``overhead_vs_z_flights_fraction`` = (wall(1 worker) - flight_s) / flight_s:
  everything outside the z-driven flights' own time (the z of each flight:
  root draws and keyed proposal noise, the pCN move, the z hash, shipping
  each chain's seed state, rebuilding seeds in the parent, thresholds,
  c.o.v., checkpoints, the exceedance curve, re-flying the nearest flights,
  dispatch gaps, start and end); the definition of this field before the
  bare flights were measured;
- ``overhead_cpu_fraction``: the same from CPU time: (CPU of the parent and
  the worker during the run - the flights' own CPU) / the flights' CPU
  (Linux ``/proc``; immune to other load on the machine);
- ``speedup`` = wall(1 worker) / wall(2 workers);
- ``bytes_per_flight``: z bytes shipped to the workers per flight flown.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import time
from pathlib import Path

TARGET_OVERHEAD = 0.10
AERO_MODELS = ("radial_inflow", "static")


def bench_raw(aero: str, n: int = 100, duration=None) -> dict:
    raw = {"name": "bench-certify", "aero": {"model": aero}, "wind": {"model": "dryden"},
           "certify": {"event": {"metric": "max_deviation_m"}, "samples_per_level": n, "min_probability": 1e-3,
                       "max_levels": 3, "nearest_flights": 1, "seed": 1}}
    if duration is not None:
        raw["sim"] = {"duration": duration}
    return raw


def _time_one(plan, executor, scratch: Path, tag: str) -> dict:
    import pandas as pd

    from quadrun.certify.run import run_certify
    from quadrun.sweep.bench import _proc_cpu, _self_cpu

    out = scratch / tag
    pids = executor.worker_pids()
    cpu0 = _self_cpu() + _proc_cpu(pids)
    t0 = time.perf_counter()
    res = run_certify(plan, out, executor=executor, handle_signals=False)
    wall = time.perf_counter() - t0
    cpu = _self_cpu() + _proc_cpu(pids) - cpu0
    f = pd.read_parquet(out / "flights.parquet")
    shutil.rmtree(out, ignore_errors=True)
    return {"wall_s": wall, "cpu_s": cpu, "flight_s": float(f.wall_s.sum()), "flights": len(f),
            "status": "ok" if res.state == "complete" and executor.worker_pids() == pids else "failed",
            "bytes": res.problem_stats.get("bytes_sent", 0), "flight_cpu_s": res.problem_stats.get("flight_cpu_s", 0.0)}


_BARE = """
import json, sys
from quadrun.certify.bench import bench_raw
from quadrun.certify.flights import flight_spec
from quadrun.certify.run import plan_certify
from quadrun.sim.run import simulate
aero, n, flights = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
spec = flight_spec(plan_certify(bench_raw(aero, n), "bench").spec)
simulate(spec, run_id="warm-up")
walls = [float(simulate(spec.model_copy(update={"sim": spec.sim.model_copy(update={"seed": k})}),
                        run_id=f"bare-{k}").summary["wall_time_s"]) for k in range(1, flights + 1)]
print(json.dumps(sum(walls) / len(walls)))
"""


def _bare_flight_s(aero: str, n: int, flights: int = 40) -> float:
    """Mean ``wall_time_s`` of the bench's spec flown from its seed (``sim.seed`` 1..flights) in a fresh process.

    A sweep worker's flight: its run id given (a sweep makes them when it
    plans), the white noise drawn from the seed inside ``simulate``, summary
    only as a certify flight. A fresh process, so the parent's heap after
    the certify runs does not weigh on it.
    """
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _BARE, aero, str(n), str(flights)], capture_output=True, text=True,
                          check=True)
    return float(json.loads(proc.stdout.strip().splitlines()[-1]))


def certify_bench(repeat: int = 1, n: int = 1000) -> list[dict]:
    return [_bench_one(aero, repeat, n) for aero in AERO_MODELS]


def _bench_one(aero: str, repeat: int, n: int) -> dict:
    from quadrun.certify.run import plan_certify
    from quadrun.sweep.executors import LocalExecutor

    plan = plan_certify(bench_raw(aero, n), "bench")
    warm = plan_certify(bench_raw(aero, 20, duration=1.0), "bench")
    scratch = Path(tempfile.mkdtemp(prefix="quadrun-certify-bench-"))
    timings: dict[int, dict] = {}
    try:
        for workers in (1, 2):
            ex = LocalExecutor(workers)
            ex.start()
            try:
                _time_one(warm, ex, scratch, f"warm-{workers}")
                best = None
                for k in range(max(1, repeat)):
                    t = _time_one(plan, ex, scratch, f"w{workers}-{k}")
                    if best is None or t["wall_s"] < best["wall_s"]:
                        best = t
                timings[workers] = best
            finally:
                ex.close()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    one, two = timings[1], timings[2]
    bare_s = _bare_flight_s(aero, n) * one["flights"]
    overhead = (one["wall_s"] - bare_s) / bare_s
    return {
        "name": f"certify-straight-{'radial' if aero == 'radial_inflow' else aero}-dryden",
        "status": "ok" if one["status"] == two["status"] == "ok" else "failed",
        "aero_model": aero,
        "flights": one["flights"],
        "flight_s": one["flight_s"],
        "bare_flight_s": bare_s,
        "wall_1_worker_s": one["wall_s"],
        "wall_2_workers_s": two["wall_s"],
        "speedup": one["wall_s"] / two["wall_s"] if two["wall_s"] > 0 else math.nan,
        "overhead_fraction": overhead,
        "overhead_vs_z_flights_fraction": (one["wall_s"] - one["flight_s"]) / one["flight_s"],
        "overhead_fraction_2": (2 * two["wall_s"] - two["flight_s"]) / two["flight_s"],
        "overhead_cpu_fraction": (one["cpu_s"] - one["flight_cpu_s"]) / one["flight_cpu_s"],
        "bytes_per_flight": one["bytes"] / one["flights"],
        "flights_per_s_2_workers": two["flights"] / two["wall_s"],
        "target_met": bool(overhead <= TARGET_OVERHEAD),
    }


if __name__ == "__main__":
    print(json.dumps(certify_bench(), indent=2))
