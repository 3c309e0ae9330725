"""Fly one experiment: prepare the arrays, run the compiled loop, summarise.

:func:`simulate` is the library entry point (``quadrun.simulate``). It never
raises for a run that goes unstable: that run ends early with status
``diverged`` and the time and reason in the summary. Bad specs and bad input
files raise :class:`~quadrun.errors.QuadrunError` before anything runs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from quadrun.controller import controller_params
from quadrun.controller.backstepping import sin_cos
from quadrun.limits import flight_steps
from quadrun.paths import path_reference
from quadrun.paths.corridor import run_geometry
from quadrun.results.ids import run_id_for
from quadrun.results.summary import summary_from_metrics
from quadrun.rotor import build_rotor
from quadrun.sim.columns import N_COLUMNS, TS_COLUMNS
from quadrun.sim.kernel import OK, STATUS_TEXT, run_steps
from quadrun.sim.metrics import new_metrics
from quadrun.sim.state import NX, X_ATT, X_FILT, X_POS, X_VEL
from quadrun.spec import ExperimentSpec, load_spec
from quadrun.vehicle import vehicle_params
from quadrun.wind import BuildContext, build_wind
from quadrun.wind.base import STATE_SIZE

if TYPE_CHECKING:  # pandas is imported for Result.timeseries only: a summary-only sweep worker never loads it
    import pandas as pd


@dataclass
class Result:
    """One flight's outcome.

    ``record`` is the per-step array (columns
    :data:`~quadrun.sim.columns.TS_COLUMNS`) of steps 0, e, 2e, ... with
    e = ``record_every`` (1 by default: every step; see :func:`simulate`);
    ``timeseries`` the stored time series as a DataFrame (with ``run_id``):
    the record decimated to ``output.timeseries_every`` where the spec asks
    for a decimated one. ``metrics`` are the in-kernel metrics
    (:mod:`quadrun.sim.metrics`) the summary was built from.
    """

    spec: ExperimentSpec
    run_id: str
    status: str
    summary: dict[str, Any]
    record: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)
    record_every: int = 1
    metrics: Optional[np.ndarray] = None
    timing: dict[str, float] = field(default_factory=dict)  # s: prepare (path_s, wind_s incl. noise), kernel_s
    _timeseries: Optional[pd.DataFrame] = None

    @property
    def timeseries(self) -> pd.DataFrame:
        if self._timeseries is None:
            import pandas as pd

            every = max(self.spec.output.record_every, 1)
            have = max(self.record_every, 1)
            step = every // have if every % have == 0 else 1
            df = pd.DataFrame(self.record[::step], columns=list(TS_COLUMNS))
            df.insert(0, "run_id", self.run_id)
            self._timeseries = df
        return self._timeseries


@dataclass
class Prepared:
    """Everything the loop needs, built once per run."""

    n_steps: int
    dt: float
    ref: np.ndarray
    x0: np.ndarray
    veh: np.ndarray
    ctrl: np.ndarray
    rotor: Any
    wind: Any
    noise: np.ndarray
    div: np.ndarray
    corridor: np.ndarray  # corridor geometry (quadrun.paths.corridor; no vertices: no corridor)
    wind_s: float = 0.0  # wall time of building the wind source and its noise


def preview_time(ctrl_spec) -> float:
    """Look-ahead of the attitude feed-forward, s (default 2/Lambda of roll and pitch)."""
    if ctrl_spec.preview_s is not None:
        return float(ctrl_spec.preview_s)
    return 2.0 / (0.5 * (ctrl_spec.Lambda[0] + ctrl_spec.Lambda[1]))


@dataclass(frozen=True)
class PathTables:
    """A run's planned-path arrays (:func:`path_tables`); shared by the runs that fly the same path: read only."""

    ref: np.ndarray  # (2 n_steps + 1, 18): the kernel's ``ref`` (module docstring of quadrun.sim.kernel)
    corridor: np.ndarray  # corridor geometry (quadrun.paths.corridor)
    altitude_range: tuple[float, float]  # m, of the planned positions
    xy_range: tuple[float, float, float, float]  # m: x min, x max, y min, y max


_PATH_CACHE: dict[tuple, PathTables] = {}
_PATH_CACHE_SIZE = 4  # distinct paths kept per process (a Monte Carlo batch flies one)


def _path_key(spec: ExperimentSpec, dt: float, n_steps: int) -> Optional[tuple]:
    """What a run's path tables depend on; None when they are not to be cached (a path read from a file,
    which may change between calls of a long-lived process)."""
    if getattr(spec.path, "file", None) is not None:
        return None
    # missions plan for the vehicle, its rotor limits and its controller (quadrun.paths.waypoints); the
    # preview lead is the controller's: the key holds every section the tables can read
    return (dt, n_steps, spec.path.model_dump_json(), spec.vehicle.model_dump_json(),
            spec.aero.model_dump_json(), spec.controller.model_dump_json())


def path_tables(spec: ExperimentSpec, dt: float, n_steps: int) -> PathTables:
    """The planned path sampled at half steps, with the preview ``controller.preview_s`` later, and its corridor.

    Runs that share the path (a seed-only Monte Carlo: every run of a sweep
    worker) share one set of arrays (the last few are kept per process); the
    kernel only reads them.
    """
    key = _path_key(spec, dt, n_steps)
    hit = _PATH_CACHE.get(key) if key is not None else None
    if hit is not None:
        return hit
    t_half = np.arange(2 * n_steps + 1) * (0.5 * dt)
    reference = path_reference(spec.path, t_half, spec)
    lead = preview_time(spec.controller)
    later = path_reference(spec.path, t_half + lead, spec) if lead > 0 else reference
    psi_sin, psi_cos = sin_cos(reference.table[:, 9])
    ref = np.ascontiguousarray(np.column_stack([reference.table, later.acc, later.vel, psi_sin, psi_cos]))
    corridor = run_geometry(spec, t_half[0::2], ref[0::2, 0:3])
    pos = reference.pos
    alt = -pos[:, 2]
    tables = PathTables(
        ref=ref, corridor=corridor, altitude_range=(float(alt.min()), float(alt.max())),
        xy_range=(float(pos[:, 0].min()), float(pos[:, 0].max()), float(pos[:, 1].min()), float(pos[:, 1].max())),
    )
    if key is not None:
        _keep(_PATH_CACHE, key, tables)
    return tables


def _keep(cache: dict, key: tuple, value) -> None:
    """Store ``value`` in a per-process cache of the last :data:`_PATH_CACHE_SIZE` keys (oldest out first)."""
    if len(cache) >= _PATH_CACHE_SIZE:
        cache.pop(next(iter(cache)))
    cache[key] = value


_ROTOR_CACHE: dict[tuple, Any] = {}


def rotor_pack(spec: ExperimentSpec):
    """:func:`quadrun.rotor.build_rotor` of the run, shared by the runs with the same rotor and vehicle
    (the kernel only reads the arrays); a blade geometry read from a file is built anew each time."""
    if spec.aero.radial_inflow.geometry != "builtin":
        return build_rotor(spec.aero, spec.vehicle)
    key = (spec.aero.model_dump_json(), spec.vehicle.model_dump_json())
    pack = _ROTOR_CACHE.get(key)
    if pack is None:
        pack = build_rotor(spec.aero, spec.vehicle)
        _keep(_ROTOR_CACHE, key, pack)
    return pack


def prepare(spec: ExperimentSpec, noise: Optional[np.ndarray] = None) -> Prepared:
    """Build the run's arrays; ``noise`` replaces the wind model's seeded white noise (same shape)."""
    dt = float(spec.sim.dt)
    n_steps = flight_steps(spec)  # validate_spec checked it already (with the file name)
    tables = path_tables(spec, dt, n_steps)
    ref, corridor = tables.ref, tables.corridor
    x0 = np.zeros(NX)
    x0[X_POS:X_POS + 3] = ref[0, 0:3]
    x0[X_VEL:X_VEL + 3] = ref[0, 3:6]
    x0[X_ATT + 2] = ref[0, 9]  # yaw, and its filtered command
    x0[X_FILT + 2] = ref[0, 9]
    t_wind = time.perf_counter()
    ctx = BuildContext(
        dt=dt, n_steps=n_steps, duration=n_steps * dt, seed=int(spec.sim.seed),
        altitude_range=tables.altitude_range, xy_range=tables.xy_range,
    )
    wind = build_wind(spec.wind, ctx)
    noise = np.ascontiguousarray(wind.noise(n_steps) if noise is None else noise, dtype=np.float64)
    wind_s = time.perf_counter() - t_wind
    d = spec.sim.divergence
    div = np.array([np.deg2rad(d.max_tilt_deg), d.below_ground_m, d.max_deviation_m, d.max_rate_rad_s])
    return Prepared(
        n_steps=n_steps, dt=dt, ref=ref, x0=x0, veh=vehicle_params(spec.vehicle),
        ctrl=controller_params(spec.controller), rotor=rotor_pack(spec),
        wind=wind, noise=noise, div=div, corridor=corridor, wind_s=wind_s,
    )


def record_rows(n_steps: int, every: int) -> int:
    """Rows of a record that keeps steps 0, every, 2 every, ... of 0..n_steps (0 rows for every = 0)."""
    return n_steps // every + 1 if every > 0 else 0


def _as_spec(spec) -> ExperimentSpec:
    if isinstance(spec, str):
        return load_spec(spec)
    if isinstance(spec, dict):
        return load_spec(data=spec)
    return spec


@dataclass
class Flight:
    """One flight between :func:`start_flight` and :func:`finish_flight`: its arrays and its loop state."""

    spec: ExperimentSpec
    run_id: str
    prep: Prepared
    every: int  # record stride (0: summary only)
    out: np.ndarray  # the record rows kept
    row: np.ndarray  # scratch row
    metrics: np.ndarray
    x: np.ndarray
    wstate: np.ndarray
    t0: float  # perf_counter at the start (wall time of the run)
    prepare_s: float
    status: int = OK
    k_end: int = 0
    kernel_s: float = 0.0


def start_flight(spec, run_id: Optional[str] = None, record: str = "full", z: Optional[np.ndarray] = None) -> Flight:
    """Resolve, prepare and allocate one flight (everything before the compiled loop); ``z``: see :func:`simulate`."""
    spec = _as_spec(spec)
    if record not in ("full", "output"):
        raise ValueError(f"record: must be 'full' or 'output', got {record!r}")
    t0 = time.perf_counter()
    noise = None
    if z is not None:
        from quadrun.certify.layout import z_layout

        spec, noise = z_layout(spec).resolve(z)
    rid = run_id or run_id_for(spec)
    t_prep = time.perf_counter()
    prep = prepare(spec, noise)
    every = 1 if record == "full" else spec.output.record_every
    return Flight(spec=spec, run_id=rid, prep=prep, every=every,
                  out=np.zeros((record_rows(prep.n_steps, every), N_COLUMNS)), row=np.zeros(N_COLUMNS),
                  metrics=new_metrics(spec.aero.rpm_min, spec.aero.rpm_max), x=prep.x0.copy(), wstate=np.zeros(STATE_SIZE), t0=t0,
                  prepare_s=time.perf_counter() - t_prep, k_end=prep.n_steps)


def fly_windows(f: Flight, windows) -> None:
    """Run the compiled loop over the wind source's windows (the single-flight path)."""
    p, r, w = f.prep, f.prep.rotor, f.prep.wind
    t = time.perf_counter()
    for k0, k1, fields, coef in windows:
        f.status, f.k_end = run_steps(
            k0, k1, p.n_steps, p.dt, f.x, p.ref, p.veh, p.ctrl, r.kind, r.rp, r.rtab,
            w.kind, w.p, fields, coef, w.prof, f.wstate, p.noise, p.div, f.out, max(f.every, 1), f.row, f.metrics,
            p.corridor,
        )
        if f.status != OK:
            break
    f.kernel_s += time.perf_counter() - t


def finish_flight(f: Flight) -> Result:
    """The :class:`Result` of a flown flight: summary from its metrics, the record rows reached."""
    f.prep.wind.close()
    wall = time.perf_counter() - f.t0
    rec = f.out[: record_rows(f.k_end, f.every)]
    if f.status == OK:
        state, message, t_div = "ok", "", math.nan
    else:
        state, message, t_div = "diverged", STATUS_TEXT[f.status], float(f.k_end * f.prep.dt)
    summary = summary_from_metrics(f.metrics, run_id=f.run_id, status=state, message=message, spec=f.spec,
                                   wall_time_s=wall, diverged_at_s=t_div)
    return Result(spec=f.spec, run_id=f.run_id, status=state, summary=summary, record=rec, info=dict(f.prep.wind.info),
                  record_every=f.every, metrics=f.metrics,
                  timing={"prepare_s": f.prepare_s, "wind_s": f.prep.wind_s, "kernel_s": f.kernel_s})


def simulate(spec: ExperimentSpec | dict | str, *, run_id: Optional[str] = None, record: str = "full",
             z: Optional[np.ndarray] = None) -> Result:
    """Fly one experiment.

    Parameters
    ----------
    spec : an :class:`ExperimentSpec`, a mapping, or a path to a YAML spec.
    run_id : id to record (default: :func:`quadrun.results.run_id_for`).
    record : ``"full"`` keeps every step in ``Result.record`` (whatever the
        output stores); ``"output"`` keeps only what ``output.timeseries``
        stores (every ``timeseries_every``-th step, or nothing for
        ``summary``: what sweeps use). The summary is the same either way
        (built from the in-kernel metrics).
    z : the flight's random inputs as one standard-normal vector (layout:
        :func:`quadrun.certify.layout.z_layout`): turbulence white noise,
        ``sweep.random`` parameters, the field's start time and offset. With
        ``z`` drawn from the seed (``z_layout(spec).from_seed()``) the flight is
        bit-identical to ``simulate(spec)``.

    Returns
    -------
    Result with ``status`` ``ok`` or ``diverged``.
    """
    f = start_flight(spec, run_id, record, z)
    try:
        fly_windows(f, f.prep.wind.windows(np.arange(f.prep.n_steps) * f.prep.dt))
    finally:
        f.prep.wind.close()
    return finish_flight(f)
