"""``quadrun bench``: how fast the built-in cases fly.

Each case runs in a fresh Python process (so warm-up and memory are its
own): the first ``simulate`` call is timed as ``warmup_s`` (loading or
compiling the kernels, building tables and any first-use setup such as
generating the default wind field), then ``repeat`` timed calls, the best
giving ``real_time_factor`` = simulated seconds per wall second on one core.
``peak_rss_mb`` is the process's peak resident memory. Cases whose model is
not available in this build are reported with status ``unavailable``.

Mission cases: ``survey-radial-field`` flies a 10-minute lawn-mower survey
(:func:`lawnmower`: 200 m lanes 15 m apart over 150 m at 30 m, 5 m/s,
gentle 1 m/s^2 and 1 m/s^3 limits) through the built-in field with the
radial-inflow rotor, corridor metric included; ``plan-200`` times the
planning of a 200-waypoint mission (:func:`plan_200`; ``plan_s`` wall and
``plan_cpu_s`` process CPU time, best of ``repeat``; ``warmup_s`` the first,
with the kernels' loading).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from typing import Optional


def lawnmower(width: float = 200.0, depth: float = 150.0, spacing: float = 15.0, height: float = 30.0) -> list:
    """Waypoints ``[x, y, h]`` (m) of a lawn-mower survey: lanes of ``width`` along x, ``spacing``
    apart, northward (-y) over ``depth``, at ``height``."""
    n = int(round(depth / spacing)) + 1
    out = []
    for i in range(n):
        xs = (0.0, width) if i % 2 == 0 else (width, 0.0)
        out += [[xs[0], -i * spacing, height], [xs[1], -i * spacing, height]]
    return out


SURVEY = ["path.kind=waypoints", "path.waypoints=" + json.dumps(lawnmower()), "path.max_speed=5.0",
          "path.max_accel=1.0", "path.max_jerk=1.0", "path.corridor.horizontal=2.0", "path.corridor.vertical=1.5"]

# name -> spec overrides (on the built-in defaults: the paper's straight path)
CASES: dict[str, list[str]] = {
    "straight-static-none": ["aero.model=static", "wind.model=none"],
    "straight-static-shear": ["aero.model=static", "wind.model=shear"],
    "straight-radial-none": ["aero.model=radial_inflow", "wind.model=none"],
    "straight-radial-shear": ["aero.model=radial_inflow", "wind.model=shear"],
    "straight-radial-dryden": ["aero.model=radial_inflow", "wind.model=dryden"],
    "straight-radial-field": ["aero.model=radial_inflow", "wind.model=field"],
    "straight-radial-pod": ["aero.model=radial_inflow", "wind.model=pod"],
    "survey-radial-field": SURVEY + ["aero.model=radial_inflow", "wind.model=field"],
    # the field at a time of day (column model under the paper's sinusoidal forcing): as fast as without
    "straight-radial-field-clock": ["aero.model=radial_inflow", "wind.model=field", "wind.field.clock_h=12",
                                    "wind.column.forcing.kind=sinusoidal"],
    # issue 11's fidelity options together: 30-ms motor lag, empirical descent model, through the field
    "straight-fidelity-field": [
        "aero.model=radial_inflow", "wind.model=field", "vehicle.motor.time_constant=0.03", "aero.descent_model=empirical",
    ],
    # the same with Johnson's combined-flow VRS model instead of the axial empirical curve
    "straight-combined-field": [
        "aero.model=radial_inflow", "wind.model=field", "vehicle.motor.time_constant=0.03", "aero.descent_model=combined",
    ],
}
ROTOR_INVERSE_CASE = "rotor-inverse-radial"  # the single-rotor inverse solve (not a flight)
PLAN_CASE = "plan-200"  # planning a 200-waypoint mission (not a flight)
EXTRA_CASES = (ROTOR_INVERSE_CASE, PLAN_CASE)  # run by their own child entries


def case_names() -> list[str]:
    """Every case ``--case`` accepts: the flights of :data:`CASES`, then the rotor inverse and planning."""
    return list(CASES) + list(EXTRA_CASES)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_case(name: str, repeat: int = 3) -> dict:
    """Time one case in this process (called in a fresh child process)."""
    from quadrun.errors import QuadrunError
    from quadrun.sim.run import simulate
    from quadrun.spec import load_spec

    spec = load_spec(overrides=CASES[name])
    try:
        t0 = time.perf_counter()
        first = simulate(spec)
        warmup = time.perf_counter() - t0
    except QuadrunError as exc:
        return {"name": name, "status": "unavailable", "message": str(exc)}
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate(spec)
        best = min(best, time.perf_counter() - t0)
    sim_time = res.summary["sim_time_s"]
    return {
        "name": name,
        "status": res.status if first.status == res.status else "inconsistent",
        "sim_time_s": sim_time,
        "wall_s": best,
        "real_time_factor": sim_time / best,
        "warmup_s": warmup,
        "peak_rss_mb": _peak_rss_mb(),
    }


def run_rotor_inverse() -> Optional[dict]:
    """Per-rotor cost of the radial-inflow inverse (if the model provides a benchmark)."""
    try:
        from quadrun.rotor.radial_inflow import bench_inverse
    except ImportError:
        return None
    t0 = time.perf_counter()
    per_solve = bench_inverse()
    return {
        "name": "rotor-inverse-radial",
        "status": "ok",
        "us_per_solve": per_solve * 1e6,
        "warmup_s": time.perf_counter() - t0,
        "peak_rss_mb": _peak_rss_mb(),
    }


def plan_200_mission():
    """The 200-waypoint mission of ``plan-200``: a random walk of 20-60 m steps at 40 m (seeded)."""
    import numpy as np

    from quadrun.paths.mission import Mission, Waypoint

    rng = np.random.default_rng(3)
    xy = np.cumsum(rng.uniform(20, 60, size=(200, 2)) * rng.choice([-1, 1], size=(200, 2)), axis=0)
    return Mission(tuple(Waypoint((float(x), float(y), -40.0), label=f"waypoint {i + 1}")
                         for i, (x, y) in enumerate(xy)))


def plan_200(repeat: int = 3) -> dict:
    """Wall time of planning the 200-waypoint mission (best of ``repeat``; blend corners, 8 m/s)."""
    from quadrun.paths.mission import Envelope, Limits, plan_mission

    mission, lim, env = plan_200_mission(), Limits(max_speed=8.0), Envelope()
    t0 = time.perf_counter()
    plan = plan_mission(mission, lim, env)
    warmup = time.perf_counter() - t0
    best = cpu = float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        plan_mission(mission, lim, env)
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return {"name": PLAN_CASE, "status": "ok", "plan_s": best, "plan_cpu_s": cpu, "legs": len(plan.legs),
            "mission_s": plan.duration, "warmup_s": warmup, "peak_rss_mb": _peak_rss_mb()}


def _child(args: list[str]) -> dict:
    cmd = [sys.executable, "-m", "quadrun.bench", *args]
    env = dict(os.environ)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["?"]
        return {"name": args[-1], "status": "failed", "message": tail[0]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_bench(cases: Optional[list[str]] = None, repeat: int = 3, sweep: bool = False,
              certify: bool = False) -> list[dict]:
    from quadrun.errors import QuadrunError

    names = cases or list(CASES) + list(EXTRA_CASES)
    unknown = [n for n in names if n not in CASES and n not in EXTRA_CASES]
    if unknown:
        raise QuadrunError(f"--case: unknown case {unknown[0]!r} (known: {', '.join([*CASES, *EXTRA_CASES])})")
    results = []
    for name in names:
        if name == "rotor-inverse-radial":
            r = _child(["--rotor-inverse"])
            if r is not None and r.get("status") != "skip":
                results.append(r)
        elif name == PLAN_CASE:
            results.append(_child(["--repeat", str(repeat), "--plan-200"]))
        else:
            results.append(_child(["--repeat", str(repeat), "--case", name]))
    if sweep:
        try:
            from quadrun.sweep.bench import sweep_bench
        except ImportError:
            results.append({"name": "sweep-64-straight", "status": "unavailable", "message": "quadrun.sweep not available"})
        else:
            results.extend(sweep_bench(repeat=repeat))
    if certify:
        from quadrun.certify.bench import certify_bench

        results.extend(certify_bench(repeat=repeat))
    return results


def format_table(results: list[dict]) -> str:
    lines = [f"{'case':28s} {'status':12s} {'x real time':>12s} {'warm-up s':>10s} {'peak MB':>9s}  notes"]
    for r in results:
        rtf = r.get("real_time_factor")
        note = r.get("message", "")
        if "us_per_solve" in r:
            note = f"{r['us_per_solve']:.2f} us per rotor inverse solve"
        if "plan_s" in r:
            note = (f"{r['plan_s']:.3f} s ({r['plan_cpu_s']:.3f} s CPU) to plan {r['legs'] - 2} legs + take-off and "
                    f"landing ({r['mission_s']:.0f} s mission)")
        if "speedup" in r and "overhead_per_run_ms" in r:
            note = (f"speed-up {r['speedup']:.2f}, overhead {100 * r.get('overhead_fraction', float('nan')):.1f} % "
                    f"({r.get('overhead_per_run_ms', float('nan')):.1f} ms/run)")
        elif "speedup" in r:
            note = (f"{r['flights']} flights: speed-up {r['speedup']:.2f}, overhead over bare flights "
                    f"{100 * r['overhead_fraction']:.1f} % (over the z flights' own time "
                    f"{100 * r['overhead_vs_z_flights_fraction']:.1f} %, CPU {100 * r['overhead_cpu_fraction']:.1f} %)")
        rtf_s = f"{rtf:.0f}" if rtf else "-"
        warm = f"{r['warmup_s']:.2f}" if "warmup_s" in r else "-"
        peak = f"{r['peak_rss_mb']:.0f}" if "peak_rss_mb" in r else "-"
        lines.append(f"{r['name']:28s} {r.get('status', '?'):12s} {rtf_s:>12s} {warm:>10s} {peak:>9s}  {note}")
    return "\n".join(lines)


def _main(argv: list[str]) -> None:
    if argv and argv[0] == "--rotor-inverse":
        r = run_rotor_inverse()
        print(json.dumps(r if r is not None else {"name": "rotor-inverse-radial", "status": "skip"}))
        return
    repeat = 3
    name = None
    it = iter(argv)
    for a in it:
        if a == "--repeat":
            repeat = int(next(it))
        elif a == "--case":
            name = next(it)
        elif a == "--plan-200":
            name = PLAN_CASE
    print(json.dumps(plan_200(repeat) if name == PLAN_CASE else run_case(name, repeat)))


if __name__ == "__main__":
    _main(sys.argv[1:])
