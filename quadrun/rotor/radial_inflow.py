"""Radial-inflow (blade element momentum) rotor model for the compiled loop.

The paper's model (Sec. III, Eqs. 1-5 and 9) is in :mod:`quadrun.rotor.bemt`.
This module makes it fast and couples it to the vehicle (Sec. V.B):

* C_T depends on the flight condition only through lambda_c, so
  T = rho pi R^4 w^2 C_T(lambda_c). :func:`build_table` tabulates C_T, its
  derivative and the mean inflow lambda_0 once per rotor, on a grid uniform
  in u = asinh(lambda_c / s) (fine near hover, still covering the
  |lambda_c| <= 100 reached at the lowest rpm in steep climb or descent),
  interpolated by cubic Hermite with the stored derivatives. Outside the
  table the direct solve is used. The table error against the direct solve
  is bounded in ``tests/test_rotor_table.py``.
* The inverse (rpm for a thrust at the current inflow) is a safeguarded
  Newton iteration on w^2 within [rpm_min, rpm_max] (:func:`rotor_speed`):
  no golden-section search, a few table look-ups per solve. It starts from
  a second, inverse table (:func:`newton_start`): T and the inflow fix
  zeta = lambda_c / sqrt(C_T) = -v_z sqrt(rho pi R^4 / T) / R without the
  rotor speed, and C_T(zeta) gives the speed directly, so Newton only
  polishes. In the loop (:func:`radial_inflow_solve`) the inverse table's
  C_T and lambda_0, within INVERSE_TOL = 1e-12 of the forward table's
  exact inversion, are used as they are (:func:`rotor_speed_table`):
  no iteration, no forward look-up; Newton where the table has no value.
* :func:`radial_inflow_solve` is the paper's 4-step procedure, called at
  every RK4 stage.

* ``aero.descent_model``: ``momentum`` (the paper's Eq. 3 at every climb
  ratio) or ``empirical`` (in descent, the induced velocity of the
  vortex-ring / turbulent-wake band from Leishman's measured curve, the
  windmill-brake branch of momentum theory beyond it:
  :func:`quadrun.rotor.bemt.thrust_coefficient_empirical`). The model only
  changes the table (and the direct solve beyond it); the loop is the same.
  Or ``combined``: the paper's BEMT thrust, and in the induced power of
  Eq. 9 Johnson's VRS increment over (mu, lambda_c) / lambda_h, the
  edgewise flow included (:mod:`quadrun.rotor.vrs`, :func:`torque_coefficient`).

Contract with :mod:`quadrun.rotor.kernel`: ``build_radial_inflow(aero_spec,
vehicle_spec) -> (model_params, rtab)``; the model parameters start at
``rp[8]`` (layout below), ``rtab`` is ``(TABLE_NODES + INVERSE_NODES, 6)``;
its first TABLE_NODES rows are C_T, dC_T/du,
lambda_0, dlambda_0/du at the nodes, and the two derivatives from the left
(columns 4, 5: equal to 1, 3 where the functions are smooth; they differ at
lambda_c = 0 with the empirical model, whose curve meets momentum theory
there with a kink). Column 2 is the inflow the power model uses: the mean
inflow lambda_0, or with ``empirical`` its momentum equivalent (see
:func:`~quadrun.rotor.bemt.thrust_coefficient_empirical`). The INVERSE_NODES
rows after them are the inverse table (:func:`newton_start`,
:func:`rotor_speed_table`): C_T, dC_T/dzeta, lambda_0, dlambda_0/dzeta
(columns 0-3) at zeta_k = -INVERSE_ZETA_MAX + k dzeta, on the branch of
the forward table where T(w) is monotonic; NaN elsewhere and where the
table would stray from the forward table by more than INVERSE_TOL
(:func:`_fill_inverse`).

``rp`` model parameters (after the 8 common ones of :mod:`quadrun.rotor.kernel`)::

    8  formulation (0 paper, 1 reference)   9  sigma      10 Cl_alpha (1/rad)
    11 N_b                                   12 Cd0        13 f/A
    14 kappa (induced power factor)          15 table scale s    16 table u_0
    17 table du                              18 table nodes      19 table |lambda_c| max
    20 integration start station             21 hub cut r/R (-1: none)
    22 loss-factor tolerance                 23 loss-factor iteration cap
    24 n stations                            25 b floor (N s^2)  26 k floor (N m s^2)
    27 C_T(0)                                28 descent model (0 momentum, 1 empirical, 2 combined)
    29 inverse table zeta_0                  30 inverse table dzeta
    31 inverse table nodes                   32 inverse table's first row in rtab
    33...   r/R[n], theta[n] (rad), c/R[n]
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from quadrun.jit import njit

from quadrun.errors import SpecError
from quadrun.rotor import bemt, vrs
from quadrun.rotor.geometry import load_geometry
from quadrun.rotor.mixer import mixer_solve, mixer_solve_limited
from quadrun.rotor.static import RPM_TO_RAD_S, si_coefficients

# --------------------------------------------------------------------------- table layout
#: Common rotor parameters before the model's (rp[0:8], :mod:`quadrun.rotor.kernel`).
N_COMMON = 8
#: Nodes of the C_T(lambda_c) table (odd: lambda_c = 0 is a node).
TABLE_NODES = 2049
#: s in u = asinh(lambda_c / s): node spacing in lambda_c is about s du near
#: hover (2.5e-4) and about lambda_c du far out (0.7 % of lambda_c).
TABLE_SCALE = 0.03
#: |lambda_c| covered by the table; beyond, the direct solve is used.
TABLE_LAMC_MAX = 100.0
#: Nodes of the inverse table C_T(zeta) of :func:`newton_start` (odd: zeta = 0 is a node).
INVERSE_NODES = 8193
#: |zeta| covered by the inverse table, zeta = lambda_c / sqrt(C_T): about 1 at
#: |v_z| = 5 m/s near hover; on the paper's rotor 4 reaches lambda_c = -0.55 in
#: descent and, in climb, lambda_c = 0.175 where C_T is 16 % of its hover value.
#: Beyond it the loop solves by Newton, from the hover guess.
INVERSE_ZETA_MAX = 4.0
#: Largest relative error of the inverse table's C_T and lambda_0 against the exact inversion of the forward
#: table, checked at three points per cell when the table is built (cells beyond it are not used).
INVERSE_TOL = 1e-12

P_FORM = 8
P_SIGMA = 9
P_CLA = 10
P_NB = 11
P_CD0 = 12
P_FA = 13
P_KAPPA = 14
P_TS = 15
P_TU0 = 16
P_TDU = 17
P_TN = 18
P_TMAX = 19
P_START = 20
P_HUB = 21
P_TOL = 22
P_MAXIT = 23
P_NST = 24
P_BFLOOR = 25
P_KFLOOR = 26
P_CT0 = 27
P_DESCENT = 28
P_IZ0 = 29
P_IDZ = 30
P_IN = 31
P_IROW = 32
P_GEOM = 33
#: ``aero.descent_model`` codes.
DESCENT_MODELS = {"momentum": 0.0, "empirical": 1.0, "combined": 2.0}
#: Columns of the table (module docstring).
TAB_CT, TAB_DCT, TAB_LAM, TAB_DLAM, TAB_DCT_LEFT, TAB_DLAM_LEFT = range(6)
TABLE_COLUMNS = 6
#: Step of the central differences for the empirical table's derivatives, in units of the node spacing du.
EMPIRICAL_FD_STEP = 1e-4

#: Floors on the local b_i, k_i of step 3, as fractions of the static model's
#: b, k. In flight b_i/b stays within 0.6..1.35 (|vz| <= 10 m/s, vx <= 15 m/s), so
#: the floor only acts where step 2 saturated (a rotor at w_min with C_T <= 0:
#: the secant T/w^2 there is no model of the rotor) or where a rotor windmills
#: (C_P <= 0 in fast descent with forward speed). A tiny floor there makes the
#: re-solved mixer ask for w^2 = T_i / b_i -> w_max on one stage and w_min on
#: the next, which RK4 cannot integrate; 25 % keeps the mixer sane.
COEFF_FLOOR = 0.25
#: Newton iterations of the inverse (it converges in 1-2 from the inverse table, 2-5 from the hover guess).
NEWTON_MAXIT = 60
#: Rotor speed (rad/s) below which the inflow ratios are evaluated as at this speed (a rotor at rest).
W_STILL = 1e-6


@dataclass(frozen=True)
class BemtRotor:
    """The resolved blade of one rotor: what the BEMT functions need."""

    reference: bool
    radius: float
    rho: float
    blades: int
    cl_alpha: float
    sigma: float
    cd0: float
    f_over_a: float
    kappa: float
    r: np.ndarray  # r/R at the stations
    theta: np.ndarray  # pitch incl. zero-lift angle, rad
    c_over_r: np.ndarray  # chord / R
    start: int
    hub: float
    tol: float
    empirical: bool = False  # aero.descent_model == 'empirical'
    combined: bool = False  # aero.descent_model == 'combined' (the momentum table; Johnson's VRS increment in the power)

    def key(self) -> tuple:
        return (
            self.reference, self.blades, self.cl_alpha, self.sigma, self.start, self.hub, self.tol,
            tuple(self.r), tuple(self.theta), tuple(self.c_over_r), self.empirical,
        )

    def ct(self, lam_c: float) -> tuple[float, float, float, float]:
        """Direct C_T, dC_T/dlambda_c, lambda_0, dlambda_0/dlambda_c at ``lam_c``."""
        return bemt.thrust_coefficient(
            float(lam_c), self.r, self.theta, self.c_over_r, self.sigma, self.cl_alpha, float(self.blades),
            self.reference, self.start, self.hub, self.tol, bemt.LOSS_MAXIT,
        )


def bemt_rotor(aero_spec, formulation: str | None = None) -> BemtRotor:
    """Resolve ``aero.radial_inflow`` (+ ``aero.formulation``) into a :class:`BemtRotor`.

    Raises :class:`~quadrun.errors.SpecError` when the resampled pitch is not
    positive everywhere (Eq. 3 needs theta r > 0) or the chord is negative.
    """
    ri = aero_spec.radial_inflow
    form = formulation or aero_spec.formulation
    reference = form == "reference"
    r_tab, chord_tab, twist_tab = load_geometry(ri.geometry)
    n = ri.radial_stations
    theta, chord = bemt.resample_geometry(r_tab, chord_tab, twist_tab, n, ri.zero_lift_angle_deg)
    if np.any(theta <= 0.0):
        k = int(np.argmin(theta))
        raise SpecError(
            f"aero.radial_inflow: twist + zero_lift_angle_deg must be > 0 at every station (Eq. 3), "
            f"got {np.rad2deg(theta[k]):.4g} deg at station {k + 1} of {n}"
        )
    if np.any(chord < 0.0):
        k = int(np.argmin(chord))
        raise SpecError(f"aero.radial_inflow: resampled chord is negative at station {k + 1} of {n} ({chord[k]:.4g} m)")
    r = bemt.station_radii(n)
    start, hub = bemt.integration_start(n, reference, ri.hub_cut, r)
    return BemtRotor(
        reference=reference,
        radius=ri.radius,
        rho=ri.air_density,
        blades=ri.blades,
        cl_alpha=ri.lift_curve_slope,
        sigma=bemt.solidity(ri.blades, chord, ri.radius),
        cd0=ri.profile_drag_coeff,
        f_over_a=ri.flat_plate_area_ratio,
        kappa=ri.induced_power_factor,
        r=r,
        theta=theta,
        c_over_r=chord / ri.radius,
        start=start,
        hub=hub,
        tol=bemt.REFERENCE_LOSS_TOL if reference else bemt.PAPER_LOSS_TOL,
        empirical=aero_spec.descent_model == "empirical",
        combined=aero_spec.descent_model == "combined",
    )


# --------------------------------------------------------------------------- table
@njit(cache=True)
def _fill_table(u0, du, s, r, theta, c_over_r, sig, cla, nb, reference, start, hub, tol, maxit, tab):
    for i in range(tab.shape[0]):
        u = u0 + i * du
        lam_c = s * math.sinh(u)
        ct, dct, lm, dlm = bemt.thrust_coefficient(lam_c, r, theta, c_over_r, sig, cla, nb, reference, start, hub, tol, maxit)
        jac = s * math.cosh(u)  # d lambda_c / du
        tab[i, 0] = ct
        tab[i, 1] = dct * jac
        tab[i, 2] = lm
        tab[i, 3] = dlm * jac
        tab[i, 4] = tab[i, 1]
        tab[i, 5] = tab[i, 3]


@njit(cache=True)
def _fill_table_empirical(u0, du, s, r, theta, c_over_r, sig, cla, nb, reference, start, hub, tol, maxit, tab):
    """Descent half of the table with the empirical model (the climb half is the momentum model's).

    Nodes with lambda_c < 0 hold C_T and the momentum-equivalent inflow of
    :func:`~quadrun.rotor.bemt.thrust_coefficient_empirical`; their
    derivatives in u are central differences (step EMPIRICAL_FD_STEP du).
    Every fixed point is warm-started from its neighbour's lambda_h. At lambda_c = 0 the left derivatives are the
    one-sided (second-order) differences into the descent side.
    """
    mid = (tab.shape[0] - 1) // 2  # the lambda_c = 0 node
    hu = EMPIRICAL_FD_STEP * du
    h = -1.0
    for i in range(mid - 1, -1, -1):
        u = u0 + i * du
        ct, _, le, h = bemt.thrust_coefficient_empirical(s * math.sinh(u), r, theta, c_over_r, sig, cla, nb, reference,
                                                         start, hub, tol, maxit, h)
        cp, _, lp, _ = bemt.thrust_coefficient_empirical(s * math.sinh(u + hu), r, theta, c_over_r, sig, cla, nb, reference,
                                                         start, hub, tol, maxit, h)
        cm, _, lq, _ = bemt.thrust_coefficient_empirical(s * math.sinh(u - hu), r, theta, c_over_r, sig, cla, nb, reference,
                                                         start, hub, tol, maxit, h)
        tab[i, 0] = ct
        tab[i, 1] = (cp - cm) / (2.0 * hu)
        tab[i, 2] = le
        tab[i, 3] = (lp - lq) / (2.0 * hu)
        tab[i, 4] = tab[i, 1]
        tab[i, 5] = tab[i, 3]
    # left derivatives at lambda_c = 0: (3 f(0) - 4 f(-hu) + f(-2 hu)) / (2 hu)
    c0, _, l0, h = bemt.thrust_coefficient_empirical(-1e-300, r, theta, c_over_r, sig, cla, nb, reference, start, hub,
                                                     tol, maxit)
    u = u0 + mid * du
    c1, _, l1, h1 = bemt.thrust_coefficient_empirical(s * math.sinh(u - hu), r, theta, c_over_r, sig, cla, nb, reference,
                                                      start, hub, tol, maxit, h)
    c2, _, l2, _ = bemt.thrust_coefficient_empirical(s * math.sinh(u - 2.0 * hu), r, theta, c_over_r, sig, cla, nb,
                                                     reference, start, hub, tol, maxit, h1)
    tab[mid, 4] = (3.0 * c0 - 4.0 * c1 + c2) / (2.0 * hu)
    tab[mid, 5] = (3.0 * l0 - 4.0 * l1 + l2) / (2.0 * hu)


def inverse_axis() -> tuple[float, float]:
    """(zeta_0, dzeta) of the inverse table: zeta uniform on [-INVERSE_ZETA_MAX, INVERSE_ZETA_MAX]."""
    return -INVERSE_ZETA_MAX, 2.0 * INVERSE_ZETA_MAX / (INVERSE_NODES - 1)


@njit(cache=True)
def _forward_slopes(rp, tab, lam):
    """C_T, dC_T/dlambda_c, lambda_0, dlambda_0/dlambda_c of the forward table's interpolant (table build only)."""
    ct, dct, lm = ct_lookup(rp, tab, lam)
    s = rp[P_TS]
    du = rp[P_TDU]
    i, t = _table_cell(rp, lam)
    dlm_du = (6.0 * t * (t - 1.0) * (tab[i, 2] - tab[i + 1, 2]) / du + (3.0 * t * t - 4.0 * t + 1.0) * tab[i, 3]
              + (3.0 * t * t - 2.0 * t) * tab[i + 1, 5])
    return ct, dct, lm, dlm_du / math.sqrt(s * s + lam * lam)


@njit(cache=True)
def _invert_forward(rp, tab, z, lam, a, b):
    """lambda_c with zeta(lambda_c) = lambda_c / sqrt(C_T) = z on the bracket [a, b], from ``lam``: Newton, bisecting
    where it leaves the bracket (table build only)."""
    for _ in range(200):
        ct, dct, _ = ct_lookup(rp, tab, lam)
        f = lam / math.sqrt(ct) - z
        if f < 0.0:
            a = lam
        else:
            b = lam
        nxt = lam - f * ct * math.sqrt(ct) / (ct - 0.5 * lam * dct)
        if not (a < nxt < b):
            nxt = 0.5 * (a + b)
        if nxt == lam or a == b:
            break
        lam = nxt
    return lam


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def _inverse_cell(rp, zeta):
    """(first row in rtab, t in [0, 1)) of the inverse-table cell holding ``zeta``; row -1 outside the table."""
    x = (zeta - rp[P_IZ0]) / rp[P_IDZ]
    if x >= 0.0 and x < rp[P_IN] - 1.0:
        i = int(x)
        return int(rp[P_IROW]) + i, x - i
    return -1, 0.0


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def _inverse_hermite(rtab, r, t, h, col):
    """Cubic Hermite on inverse rows r, r + 1 at t: value column ``col``, slope column ``col + 1``, spacing ``h``."""
    t2 = t * t
    omt = 1.0 - t
    return ((1.0 + 2.0 * t) * omt * omt * rtab[r, col] + t * omt * omt * h * rtab[r, col + 1]
            + t2 * (3.0 - 2.0 * t) * rtab[r + 1, col] + t2 * (t - 1.0) * h * rtab[r + 1, col + 1])


@njit(cache=True)
def _fill_inverse(rp, tab, row0, z0, dz, n):
    """The inverse table (rows row0..row0+n-1 of ``tab``) from the forward rows 0..row0-1.

    It inverts the forward table's interpolant (:func:`ct_lookup`) on its
    monotonic branch: from lambda_c = 0 outwards while C_T > 0 and dT/dS,
    proportional to D = C_T - lambda_c C_T' / 2, is > 0 (sampled 8 times
    per cell). There zeta(lambda_c) = lambda_c / sqrt(C_T) rises
    (dzeta/dlambda_c = D / C_T^1.5); each node's lambda_c is found by a
    bracketed Newton iteration, and the node holds C_T, dC_T/dzeta =
    C_T' C_T^1.5 / D, lambda_0 and dlambda_0/dzeta (columns 0-3; 4 and 5
    unused). Nodes off the branch hold NaN, and so does the left node of
    every cell whose interpolant is off the exact inversion by more than
    INVERSE_TOL (relative; lambda_0 relative to max(|lambda_0|,
    sqrt(C_T / 2))) at t = 1/4, 1/2, 3/4: the cells next to a kink of the
    forward curve (the empirical model's at lambda_c = 0) or near the
    branch's ends. Where a node is NaN the loop solves by Newton.
    """
    mid = (row0 - 1) // 2
    u0 = rp[P_TU0]
    du = rp[P_TDU]
    sc = rp[P_TS]
    ends = np.zeros(2)
    for side in range(2):
        sign = 1.0 if side == 0 else -1.0
        last = 0.0
        i = mid
        done = False
        while not done and 0 < i < row0 - 1:
            for q in range(1, 9):
                lam = sc * math.sinh(u0 + (i + sign * q / 8.0) * du)
                ct, dct, _ = ct_lookup(rp, tab, lam)
                if not (ct > 0.0 and ct - 0.5 * lam * dct > 0.0):
                    done = True
                    break
                last = lam
            i += 1 if side == 0 else -1
        ends[side] = last
    lam_hi = ends[0]
    lam_lo = ends[1]
    z_hi = lam_hi / math.sqrt(ct_lookup(rp, tab, lam_hi)[0])
    z_lo = lam_lo / math.sqrt(ct_lookup(rp, tab, lam_lo)[0])
    lams = np.full(n, np.nan)
    prev = 0.0
    for k in range(n):
        r = row0 + k
        for c in range(tab.shape[1]):
            tab[r, c] = np.nan
        z = z0 + k * dz
        if not (z_lo < z < z_hi):
            continue
        if 2 * k == n - 1:
            lam = 0.0  # zeta = 0
        else:
            start = min(max(z * math.sqrt(tab[mid, 0]), lam_lo), lam_hi) if prev == 0.0 else prev
            lam = _invert_forward(rp, tab, z, start, lam_lo, lam_hi)
            prev = lam
        lams[k] = lam
        ct, dct, lm, dlm = _forward_slopes(rp, tab, lam)
        dlam = ct * math.sqrt(ct) / (ct - 0.5 * lam * dct)  # dlambda_c / dzeta
        tab[r, 0] = ct
        tab[r, 1] = dct * dlam
        tab[r, 2] = lm
        tab[r, 3] = dlm * dlam
    # cells whose interpolant strays from the exact inversion: no table there
    bad = np.zeros(n, dtype=np.bool_)
    for k in range(n - 1):
        r = row0 + k
        if not (np.isfinite(tab[r, 0]) and np.isfinite(tab[r + 1, 0])):
            continue
        for q in range(1, 4):
            t = 0.25 * q
            z = z0 + (k + t) * dz
            lam = _invert_forward(rp, tab, z, lams[k] + t * (lams[k + 1] - lams[k]), lams[k], lams[k + 1])
            ct, _, lm = ct_lookup(rp, tab, lam)
            c_h = _inverse_hermite(tab, r, t, dz, 0)
            l_h = _inverse_hermite(tab, r, t, dz, 2)
            if not (abs(c_h - ct) <= INVERSE_TOL * ct
                    and abs(l_h - lm) <= INVERSE_TOL * max(abs(lm), math.sqrt(0.5 * ct))):
                bad[k] = True
    for k in range(n):
        if bad[k]:
            for c in range(tab.shape[1]):
                tab[row0 + k, c] = np.nan


def table_axis() -> tuple[float, float]:
    """(u_0, du) of the table: u = asinh(lambda_c / s) uniform on [-u_max, u_max]."""
    umax = math.asinh(TABLE_LAMC_MAX / TABLE_SCALE)
    return -umax, 2.0 * umax / (TABLE_NODES - 1)


@lru_cache(maxsize=32)
def _table_cached(key: tuple) -> np.ndarray:
    (reference, blades, cla, sigma, start, hub, tol, r, theta, c_over_r, empirical) = key
    u0, du = table_axis()
    tab = np.empty((TABLE_NODES + INVERSE_NODES, TABLE_COLUMNS))
    args = (u0, du, TABLE_SCALE, np.array(r), np.array(theta), np.array(c_over_r), sigma, cla, float(blades),
            reference, start, hub, tol, bemt.LOSS_MAXIT, tab[:TABLE_NODES])
    _fill_table(*args)
    if empirical:
        _fill_table_empirical(*args)
    axis = np.zeros(P_GEOM)  # the table axis entries of rp, for ct_lookup on the forward rows
    axis[[P_TS, P_TU0, P_TDU, P_TN, P_TMAX]] = (TABLE_SCALE, u0, du, float(TABLE_NODES), TABLE_LAMC_MAX)
    z0, dz = inverse_axis()
    _fill_inverse(axis, tab, TABLE_NODES, z0, dz, INVERSE_NODES)
    tab.flags.writeable = False
    return tab


def build_table(rotor: BemtRotor) -> np.ndarray:
    """C_T(lambda_c) table of ``rotor`` (memoised per blade, formulation and descent model in-process).

    Columns (module docstring): C_T, dC_T/du, lambda_0 (or the empirical
    model's momentum-equivalent inflow), its derivative, and the two
    derivatives from the left, at u_i = u_0 + i du, lambda_c = s sinh(u).
    The momentum table takes about 30 ms, the empirical one about 2 s.
    Returns a fresh writeable copy.
    """
    return _table_cached(rotor.key()).copy()


# --------------------------------------------------------------------------- build
def model_params(rotor: BemtRotor, b_si: float, k_si: float) -> np.ndarray:
    """The model part of ``rp`` (from index 8), layout in the module docstring."""
    n = rotor.r.shape[0]
    u0, du = table_axis()
    head = np.zeros(P_GEOM - N_COMMON)
    vals = {
        P_FORM: 1.0 if rotor.reference else 0.0,
        P_SIGMA: rotor.sigma,
        P_CLA: rotor.cl_alpha,
        P_NB: float(rotor.blades),
        P_CD0: rotor.cd0,
        P_FA: rotor.f_over_a,
        P_KAPPA: rotor.kappa,
        P_TS: TABLE_SCALE,
        P_TU0: u0,
        P_TDU: du,
        P_TN: float(TABLE_NODES),
        P_TMAX: TABLE_LAMC_MAX,
        P_START: float(rotor.start),
        P_HUB: rotor.hub,
        P_TOL: rotor.tol,
        P_MAXIT: float(bemt.LOSS_MAXIT),
        P_NST: float(n),
        P_BFLOOR: COEFF_FLOOR * b_si,
        P_KFLOOR: COEFF_FLOOR * k_si,
        P_CT0: rotor.ct(0.0)[0],
        P_DESCENT: DESCENT_MODELS["empirical" if rotor.empirical else "combined" if rotor.combined else "momentum"],
        P_IZ0: inverse_axis()[0],
        P_IDZ: inverse_axis()[1],
        P_IN: float(INVERSE_NODES),
        P_IROW: float(TABLE_NODES),
    }
    for idx, v in vals.items():
        head[idx - N_COMMON] = v
    return np.concatenate([head, rotor.r, rotor.theta, rotor.c_over_r])


def build_radial_inflow(aero_spec, vehicle_spec):
    """``(model_params, rtab)`` of the radial-inflow model for ``aero`` (see the module docstring).

    The table build takes about 30 ms (first time per blade and formulation in
    a process; memoised after that).
    """
    rotor = bemt_rotor(aero_spec)
    b_si, k_si = si_coefficients(aero_spec.static.b_N_per_rpm2, aero_spec.static.k_Nm_per_rpm2)
    return model_params(rotor, b_si, k_si), build_table(rotor)


def full_params(aero_spec, arm: float = 0.225, formulation: str | None = None) -> tuple[np.ndarray, np.ndarray, BemtRotor]:
    """Complete ``rp`` (common + model), ``rtab`` and the blade, for a single rotor."""
    from quadrun.rotor.kernel import common_params  # kernel imports this module

    rotor = bemt_rotor(aero_spec, formulation)
    b_si, k_si = si_coefficients(aero_spec.static.b_N_per_rpm2, aero_spec.static.k_Nm_per_rpm2)
    common = common_params(
        b_si, k_si, arm, aero_spec.rpm_min * RPM_TO_RAD_S, aero_spec.rpm_max * RPM_TO_RAD_S, rotor.radius, rotor.rho
    )
    rp = np.concatenate([common, model_params(rotor, b_si, k_si)])
    return rp, build_table(rotor), rotor


# --------------------------------------------------------------------------- compiled kernels
@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def ct_direct(rp, lam_c):
    """C_T, dC_T/dlambda_c, lambda_0 by the direct BEMT solve with the blade stored in ``rp``.

    With the empirical descent model (rp[P_DESCENT]) and lambda_c < 0: its
    C_T and momentum-equivalent inflow; the slope returned is the momentum
    model's (only the Newton steps of :func:`rotor_speed` use it, and they
    are safeguarded).
    """
    n = int(rp[P_NST])
    r = rp[P_GEOM:P_GEOM + n]
    th = rp[P_GEOM + n:P_GEOM + 2 * n]
    cr = rp[P_GEOM + 2 * n:P_GEOM + 3 * n]
    ct, dct, lm, _ = bemt.thrust_coefficient(
        lam_c, r, th, cr, rp[P_SIGMA], rp[P_CLA], rp[P_NB], rp[P_FORM] > 0.5, int(rp[P_START]), rp[P_HUB],
        rp[P_TOL], int(rp[P_MAXIT]),
    )
    if 0.5 < rp[P_DESCENT] < 1.5 and lam_c < 0.0:
        ct, _, lm, _ = bemt.thrust_coefficient_empirical(
            lam_c, r, th, cr, rp[P_SIGMA], rp[P_CLA], rp[P_NB], rp[P_FORM] > 0.5, int(rp[P_START]), rp[P_HUB],
            rp[P_TOL], int(rp[P_MAXIT]),
        )
    return ct, dct, lm


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def _table_cell(rp, lam_c):
    """(node i, t in [0, 1]) of the forward-table cell holding ``lam_c``: u = asinh(lambda_c / s) = u_0 + (i + t) du."""
    x = (math.asinh(lam_c / rp[P_TS]) - rp[P_TU0]) / rp[P_TDU]
    i = int(math.floor(x))
    nn = int(rp[P_TN])
    if i < 0:
        i = 0
    elif i > nn - 2:
        i = nn - 2
    return i, x - i


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def ct_lookup(rp, rtab, lam_c):
    """C_T, dC_T/dlambda_c and lambda_0 at ``lam_c`` from the table (cubic Hermite in u).

    Outside |lambda_c| <= rp[19] the direct solve is used instead.
    """
    s = rp[P_TS]
    if not abs(lam_c) <= rp[P_TMAX]:
        return ct_direct(rp, lam_c)
    du = rp[P_TDU]
    i, t = _table_cell(rp, lam_c)
    t2 = t * t
    omt = 1.0 - t
    h00 = (1.0 + 2.0 * t) * omt * omt
    h10 = t * omt * omt
    h01 = t2 * (3.0 - 2.0 * t)
    h11 = t2 * (t - 1.0)
    f0 = rtab[i, 0]
    f1 = rtab[i + 1, 0]
    m0 = rtab[i, 1]
    m1 = rtab[i + 1, 4]
    ct = h00 * f0 + h10 * du * m0 + h01 * f1 + h11 * du * m1
    dct_du = 6.0 * t * (t - 1.0) * (f0 - f1) / du + (3.0 * t2 - 4.0 * t + 1.0) * m0 + (3.0 * t2 - 2.0 * t) * m1
    lm = h00 * rtab[i, 2] + h10 * du * rtab[i, 3] + h01 * rtab[i + 1, 2] + h11 * du * rtab[i + 1, 5]
    return ct, dct_du / math.sqrt(s * s + lam_c * lam_c), lm


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def torque_coefficient(rp, ct, lam_mean, lam_c, mu):
    """C_Q = C_P of paper Eq. (9) with the rotor's sigma, Cd0, f/A, kappa from ``rp``.

    With the ``combined`` descent model (rp[P_DESCENT] = 2) the induced
    power gets Johnson's VRS increment: + kappa C_T lambda_h
    Delta(mu / lambda_h, lambda_c / lambda_h), lambda_h = sqrt(C_T / 2)
    (:func:`quadrun.rotor.vrs.vrs_increment`; zero outside the VRS region).
    """
    cq = bemt.power_coefficient(ct, lam_mean, lam_c, mu, rp[P_SIGMA], rp[P_CD0], rp[P_FA], rp[P_KAPPA])
    if rp[P_DESCENT] > 1.5 and lam_c < 0.0 and ct > 0.0:
        lh = math.sqrt(0.5 * ct)
        cq += rp[P_KAPPA] * ct * lh * vrs.vrs_increment(mu / lh, lam_c / lh)
    return cq


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def _inverse_ct(rp, rtab, thrust, vz, kk):
    """(C_T, lambda_0) off the inverse table at zeta = -vz sqrt(kk / T) / R (T > 0); NaN where it has no value."""
    r, t = _inverse_cell(rp, -vz * math.sqrt(kk / thrust) / rp[5])
    if r < 0:
        return math.nan, math.nan
    h = rp[P_IDZ]
    return _inverse_hermite(rtab, r, t, h, 0), _inverse_hermite(rtab, r, t, h, 2)


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def newton_start(rp, rtab, thrust, vz, kk):
    """Newton's first w^2 (rad/s)^2 for ``thrust`` > 0 N at body-z air-relative velocity ``vz`` m/s.

    With lambda_c = -vz / (w R) and C_T = T / (kk w^2), kk = rho pi R^4,
    zeta = lambda_c / sqrt(C_T) = -vz sqrt(kk / T) / R does not depend on
    w; the inverse table (module docstring) gives C_T(zeta) and w^2 = T /
    (kk C_T). Outside the table, or where it holds no value, the hover
    guess T / (kk C_T(0)).
    """
    c, _ = _inverse_ct(rp, rtab, thrust, vz, kk)
    if c > 0.0:  # NaN (no value) fails
        return thrust / (kk * c)
    return thrust / (kk * rp[P_CT0])


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def rotor_speed_table(rp, rtab, thrust, vz, kk):
    """:func:`rotor_speed` read off the inverse table: ``(w, ct, lam_mean, lam_c, 0.0)``, or w = -1 where it has no value.

    zeta = -vz sqrt(kk / T) / R gives C_T and lambda_0 (cubic Hermite on
    the inverse table, within INVERSE_TOL of the exact inversion of the
    forward table), w = sqrt(T / (kk C_T)) and lambda_c = -vz / (w R). No
    value for T <= 0, outside the table or its valid cells, or where w
    would leave [w_min, w_max] (the caller solves by Newton there, with its
    saturation rules).
    """
    if thrust > 0.0:
        ct, lm = _inverse_ct(rp, rtab, thrust, vz, kk)
        if ct > 0.0:  # NaN (no value) fails
            s = thrust / (kk * ct)
            if rp[3] * rp[3] <= s <= rp[4] * rp[4]:
                w = math.sqrt(s)
                return w, ct, lm, -vz / (rp[5] * w), 0.0
    return -1.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def rotor_speed(rp, rtab, thrust, vz):
    """Rotor speed w (rad/s) that gives ``thrust`` (N) at body-z air-relative velocity ``vz`` (m/s).

    Solves rho pi R^4 S C_T(lambda_c) = T for S = w^2, lambda_c = -vz / (R sqrt(S)),
    by Newton's method (dT/dS = rho pi R^4 (C_T - lambda_c C_T' / 2)) safeguarded
    by a bracket within [w_min^2, w_max^2] (rp[3], rp[4]); steps that leave the
    bracket or meet dT/dS <= 0 bisect instead. The start is
    :func:`newton_start` (the inverse table; off it the hover guess
    T / (rho pi R^4 C_T(0))). If even w_max gives less than T the speed
    saturates at w_max, if w_min already gives at least T (e.g. T <= 0) it
    saturates at w_min; both set the flag. Where T(w) is not monotonic (the
    ``reference`` formulation in steep descent below about 900 rpm) a root
    on the rising branch is returned when the iteration brackets one.

    Returns
    -------
    w, ct, lam_mean, lam_c, saturated (0.0 / 1.0)
    """
    rad = rp[5]
    kk = rp[6] * math.pi * rad**4
    smin = rp[3] * rp[3]
    smax = rp[4] * rp[4]
    tol = 1e-13 * abs(thrust) + 1e-15
    if not thrust > 0.0:  # T <= 0 (or NaN): nothing below w_min is allowed
        w = rp[3]
        lc = -vz / (rad * w)
        ct, _, lm = ct_lookup(rp, rtab, lc)
        return w, ct, lm, lc, 1.0
    s = newton_start(rp, rtab, thrust, vz, kk)
    if s < smin:
        s = smin
    elif s > smax:
        s = smax
    lo = smin
    hi = smax
    lo_ok = False  # g(lo) < 0 known
    hi_ok = False  # g(hi) > 0 known
    w = math.sqrt(s)
    lc = -vz / (rad * w)
    ct, dct, lm = ct_lookup(rp, rtab, lc)
    for _ in range(NEWTON_MAXIT):
        g = kk * s * ct - thrust
        if abs(g) <= tol:
            return w, ct, lm, lc, 0.0
        if g > 0.0:
            hi = s
            hi_ok = True
        else:
            lo = s
            lo_ok = True
        dg = kk * (ct - 0.5 * lc * dct)
        sn = s - g / dg if dg > 0.0 else -1.0
        if not (lo < sn < hi):
            # Newton left the bracket: make sure the bracket ends are known
            if g < 0.0 and not hi_ok:
                w = rp[4]
                lc = -vz / (rad * w)
                ct, dct, lm = ct_lookup(rp, rtab, lc)
                if kk * smax * ct - thrust <= tol:
                    return w, ct, lm, lc, 0.0 if kk * smax * ct - thrust >= -tol else 1.0
                hi_ok = True
            elif g > 0.0 and not lo_ok:
                w = rp[3]
                lc = -vz / (rad * w)
                ct, dct, lm = ct_lookup(rp, rtab, lc)
                if kk * smin * ct - thrust >= -tol:
                    return w, ct, lm, lc, 0.0 if kk * smin * ct - thrust <= tol else 1.0
                lo_ok = True
            sn = math.sqrt(lo * hi) if hi > 4.0 * lo else 0.5 * (lo + hi)
        if abs(sn - s) <= 1e-15 * s:
            s = sn
            w = math.sqrt(s)
            lc = -vz / (rad * w)
            ct, dct, lm = ct_lookup(rp, rtab, lc)
            return w, ct, lm, lc, 0.0
        s = sn
        w = math.sqrt(s)
        lc = -vz / (rad * w)
        ct, dct, lm = ct_lookup(rp, rtab, lc)
    return w, ct, lm, lc, 0.0


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def rotor_loads(rp, rtab, s, vz, vh, ge):
    """Speed (rad/s), thrust (N) and torque (N m) of one rotor at w^2 = ``s`` (rad/s)^2.

    T = ge rho pi R^4 w^2 C_T(lambda_c), Q = rho pi R^5 w^2 C_P (Eq. 9), with
    lambda_c = -vz / (w R), mu = vh / (w R) from the body-z and the
    horizontal air-relative velocity (m/s) and ``ge`` the ground-effect
    thrust ratio (:mod:`quadrun.rotor.ground_effect`). A rotor at rest
    (s = 0, possible with motor dynamics and ``rpm_min`` 0) gives no load.
    """
    rad = rp[5]
    kk = rp[6] * math.pi * rad**4
    kq = kk * rad
    w = math.sqrt(s)
    wd = max(w, W_STILL)
    lc = -vz / (wd * rad)
    ct, _, lm = ct_lookup(rp, rtab, lc)
    cq = torque_coefficient(rp, ct, lm, lc, vh / (wd * rad))
    return w, kk * s * ct * ge, kq * s * cq


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def radial_inflow_solve(rp, rtab, thrust, tau_x, tau_y, tau_z, vrel_b, ge, out, loads=True):
    """Rotor speeds, thrusts and torques for the commanded loads: the paper's 4-step inverse (Sec. V.B).

    1. Per-rotor thrusts T_i from the static mixer (b = rp[0], k = rp[1]).
    2. Per-rotor speed w_i by inverting the BEMT at the current inflow
       (:func:`rotor_speed_table`, where the inverse table has no value
       :func:`rotor_speed`; all rotors see the vehicle's air-relative
       velocity ``vrel_b``, body frame, z down; with the ground-effect
       thrust ratio ``ge`` the free-air rotor must give T_i / ge) and its
       Q_i (Eq. 9).
    3. Local b_i = T_i / w_i^2 = ge rho pi R^4 C_T,i and k_i = Q_i / w_i^2 =
       rho pi R^5 C_P,i; the mixer is re-solved with them
       (:func:`~quadrun.rotor.mixer.mixer_solve_limited`: where a rotor would
       leave [w_min, w_max] the yaw command is reduced first).
       b_i and k_i are floored at 25 % of the static b, k so that the mixer
       stays well posed where C_T or C_P is <= 0 (rotor at w_min in steep
       climb, windmilling in steep descent); w_i^2 outside [w_min^2, w_max^2]
       (a negative w_i^2 included) is clamped to the bound and flagged.
    4. T_i and Q_i by the BEMT at the final speeds (:func:`rotor_loads`):
       out[4:8], out[8:12]; power sum Q_i w_i (= sum C_P,i rho pi R^5 w_i^3,
       Eq. 10) in out[12].

    Writes out[0:4] w_i (rad/s), out[4:8], out[8:12], out[12], and out[16] =
    1.0 when any rotor saturated in step 2 or 4. No allocation. With
    ``loads=False`` (motor dynamics: only the commanded speeds are wanted,
    the loads come from the actual speeds) step 4 keeps the clamping but
    writes the loads the mixer of step 3 assumed, b_i w_i^2 and k_i w_i^2,
    and no power.
    """
    rad = rp[5]
    kk = rp[6] * math.pi * rad**4
    kq = kk * rad
    b = rp[0]
    k = rp[1]
    arm = rp[2]
    wmin = rp[3]
    wmax = rp[4]
    vz = vrel_b[2]
    vh = math.sqrt(vrel_b[0] * vrel_b[0] + vrel_b[1] * vrel_b[1])
    w2min = wmin * wmin
    w2max = wmax * wmax
    # step 1: thrusts of the static mixer (out[0:4] used as scratch for w^2)
    sat = mixer_solve_limited(b, b, b, b, k, k, k, k, arm, thrust, tau_x, tau_y, tau_z, w2min, w2max, out)
    # step 2: speed from the BEMT at the current inflow (the inverse table, else Newton), and local coefficients
    for i in range(4):
        t_i = b * out[i] / ge
        w, ct, lm, lc, s_i = rotor_speed_table(rp, rtab, t_i, vz, kk)
        if w < 0.0:
            w, ct, lm, lc, s_i = rotor_speed(rp, rtab, t_i, vz)
        if s_i > 0.0:
            sat = 1.0
        mu = vh / (w * rad)
        cq = torque_coefficient(rp, ct, lm, lc, mu)
        out[4 + i] = max(kk * ct * ge, rp[P_BFLOOR])
        out[8 + i] = max(kq * cq, rp[P_KFLOOR])
    # step 3: re-solve the mixer with the local b_i, k_i (yaw given up first if a rotor would saturate)
    if mixer_solve_limited(out[4], out[5], out[6], out[7], out[8], out[9], out[10], out[11], arm, thrust,
                           tau_x, tau_y, tau_z, w2min, w2max, out) > 0.0:
        sat = 1.0
    # step 4: thrust and torque at the final speeds
    power = 0.0
    for i in range(4):
        s = out[i]
        if not s >= wmin * wmin:
            s = wmin * wmin
            sat = 1.0
        elif s > wmax * wmax:
            s = wmax * wmax
            sat = 1.0
        if loads:
            w, t_i, q_i = rotor_loads(rp, rtab, s, vz, vh, ge)
            power += q_i * w
        else:
            w, t_i, q_i = math.sqrt(s), out[4 + i] * s, out[8 + i] * s
        out[i] = w
        out[4 + i] = t_i
        out[8 + i] = q_i
    out[12] = power
    out[16] = sat


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def radial_inflow_forward(rp, rtab, w, vrel_b, ge, out):
    """Thrusts, torques and power of the four rotors at the actual speeds ``w`` (rad/s).

    The forward model of :func:`radial_inflow_solve`'s step 4 at speeds
    that are states of the loop (motor dynamics): T = ge rho pi R^4 w^2
    C_T(lambda_c) with the stored table, Q from Eq. 9. Writes out[0:12] and
    the power out[12]; the saturation flag out[16] is left as it is.
    """
    vz = vrel_b[2]
    vh = math.sqrt(vrel_b[0] * vrel_b[0] + vrel_b[1] * vrel_b[1])
    power = 0.0
    for i in range(4):
        _, t_i, q_i = rotor_loads(rp, rtab, w[i] * w[i], vz, vh, ge)
        out[i] = w[i]
        out[4 + i] = t_i
        out[8 + i] = q_i
        power += q_i * w[i]
    out[12] = power


# --------------------------------------------------------------------------- vectorised single-rotor API
@njit(cache=True)
def _forward_table(rp, rtab, rpm, vx, vy, vz, thrust, torque, power):
    rad = rp[5]
    kk = rp[6] * math.pi * rad**4
    for j in range(rpm.shape[0]):
        w = rpm[j] * 2.0 * math.pi / 60.0
        lc = -vz[j] / (w * rad)
        ct, _, lm = ct_lookup(rp, rtab, lc)
        cq = torque_coefficient(rp, ct, lm, lc, math.sqrt(vx[j] ** 2 + vy[j] ** 2) / (w * rad))
        thrust[j] = kk * w * w * ct
        torque[j] = kk * rad * w * w * cq
        power[j] = torque[j] * w


@njit(cache=True)
def _forward_direct_rp(rp, rpm, vx, vy, vz, thrust, torque, power):
    """Direct solve at every point through :func:`ct_direct` (the empirical descent model included)."""
    rad = rp[5]
    kk = rp[6] * math.pi * rad**4
    for j in range(rpm.shape[0]):
        w = rpm[j] * 2.0 * math.pi / 60.0
        lc = -vz[j] / (w * rad)
        ct, _, lm = ct_direct(rp, lc)
        cq = torque_coefficient(rp, ct, lm, lc, math.sqrt(vx[j] ** 2 + vy[j] ** 2) / (w * rad))
        thrust[j] = kk * w * w * ct
        torque[j] = kk * rad * w * w * cq
        power[j] = torque[j] * w


@njit(cache=True)
def _inverse_many(rp, rtab, thrust, vx, vy, vz, polish, rpm, torque, power, sat):
    """Vectorised single-rotor inverse; ``polish`` refines w against the direct solve."""
    rad = rp[5]
    kk = rp[6] * math.pi * rad**4
    for j in range(thrust.shape[0]):
        w, ct, lm, lc, s = rotor_speed(rp, rtab, thrust[j], vz[j])
        if polish and s == 0.0:
            # Newton on the direct solve with the table slope (converges at once
            # where the table is exact; limited by the jumps of the reference
            # formulation's 1e-3 loss-factor stop otherwise)
            for _ in range(6):
                lc = -vz[j] / (w * rad)
                ct, _, lm = ct_direct(rp, lc)
                g = kk * w * w * ct - thrust[j]
                if abs(g) <= 1e-14 * thrust[j]:
                    break
                _, dct, _ = ct_lookup(rp, rtab, lc)
                dg = kk * w * (2.0 * ct - lc * dct)  # dT/dw
                if not dg > 0.0:
                    break
                wn = w - g / dg
                if wn < rp[3] or wn > rp[4]:
                    break
                w = wn
            lc = -vz[j] / (w * rad)
            ct, _, lm = ct_direct(rp, lc)
        cq = torque_coefficient(rp, ct, lm, lc, math.sqrt(vx[j] ** 2 + vy[j] ** 2) / (w * rad))
        rpm[j] = w * 60.0 / (2.0 * math.pi)
        torque[j] = kk * rad * w * w * cq
        power[j] = torque[j] * w
        sat[j] = s


def _arrays(*vals):
    arrs = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in vals])
    shape = arrs[0].shape
    return shape, [np.ascontiguousarray(a, dtype=np.float64).ravel() for a in arrs]


class RadialInflowRotor:
    """One rotor of the radial-inflow (BEMT) model, vectorised (for ``quadrun rotor`` and tests).

    Same interface as :class:`~quadrun.rotor.static.StaticRotor`. Velocities
    are those of the rotor relative to the air in the body frame, z down
    (vz < 0 is climb), m/s.

    Parameters
    ----------
    aero_spec : :class:`~quadrun.spec.schema.AeroSpec` (default: the paper's rotor).
    formulation : ``'paper'`` or ``'reference'`` (default: ``aero_spec.formulation``).
    """

    name = "radial_inflow"

    def __init__(self, aero_spec=None, formulation: str | None = None):
        if aero_spec is None:
            from quadrun.spec.schema import AeroSpec

            aero_spec = AeroSpec()
        self.aero = aero_spec
        self.rp, self.rtab, self.blade = full_params(aero_spec, formulation=formulation)
        self.formulation = "reference" if self.blade.reference else "paper"

    @classmethod
    def from_spec(cls, aero_spec, formulation: str | None = None) -> "RadialInflowRotor":
        return cls(aero_spec, formulation)

    def thrust_coefficient(self, lam_c, method: str = "direct") -> np.ndarray:
        """C_T = T / (rho pi R^2 V_tip^2) at climb inflow ratios ``lam_c`` (direct solve or table)."""
        lam = np.asarray(lam_c, dtype=float)
        f = (lambda x: ct_direct(self.rp, x)[0]) if method == "direct" else (lambda x: ct_lookup(self.rp, self.rtab, x)[0])
        return np.vectorize(lambda x: f(float(x)))(lam)

    def forward(self, rpm, vx=0.0, vy=0.0, vz=0.0, method: str = "direct") -> dict[str, np.ndarray]:
        """Thrust (N), torque (N m), power (W) at ``rpm`` (> 0).

        ``method='direct'`` solves the BEMT at every point (paper Eqs. 3-5, 9);
        ``'table'`` uses the C_T(lambda_c) table of the simulation loop.
        """
        shape, (r, x, y, z) = _arrays(rpm, vx, vy, vz)
        t, q, p = np.empty_like(r), np.empty_like(r), np.empty_like(r)
        if method == "direct" and (self.blade.empirical or self.blade.combined):
            _forward_direct_rp(self.rp, r, x, y, z, t, q, p)
        elif method == "direct":
            b = self.blade
            bemt.forward_direct(
                r, x, y, z, b.radius, b.rho, b.r, b.theta, b.c_over_r, b.sigma, b.cl_alpha, float(b.blades),
                b.reference, b.start, b.hub, b.tol, bemt.LOSS_MAXIT, b.cd0, b.f_over_a, b.kappa, t, q, p,
            )
        elif method == "table":
            _forward_table(self.rp, self.rtab, r, x, y, z, t, q, p)
        else:
            raise ValueError(f"method must be 'direct' or 'table', got {method!r}")
        return {"thrust_N": t.reshape(shape), "torque_Nm": q.reshape(shape), "power_W": p.reshape(shape)}

    def inverse(self, thrust, vx=0.0, vy=0.0, vz=0.0, polish: bool = True) -> dict[str, np.ndarray]:
        """Rotor speed (rpm), torque (N m), power (W) and saturation flag for ``thrust`` (N).

        The table-based Newton inverse of the simulation loop, then (``polish``)
        refined against the direct solve so that ``forward(inverse(T)) = T``.
        Speeds are limited to [rpm_min, rpm_max]; ``saturated`` is True where
        no speed in that range gives the thrust.
        """
        shape, (t, x, y, z) = _arrays(thrust, vx, vy, vz)
        rpm, q, p, s = (np.empty_like(t) for _ in range(4))
        _inverse_many(self.rp, self.rtab, t, x, y, z, polish, rpm, q, p, s)
        for bound in (self.aero.rpm_min, self.aero.rpm_max):  # undo the rad/s round trip at the bounds
            rpm[np.abs(rpm - bound) <= 1e-12 * bound] = bound
        return {
            "rpm": rpm.reshape(shape), "torque_Nm": q.reshape(shape), "power_W": p.reshape(shape),
            "saturated": (s > 0.5).reshape(shape),
        }

    def hover(self, thrust: float) -> dict[str, float]:
        """Hover speed (rpm) for ``thrust`` (N) and the hover inflow ratio lambda_h = sqrt(C_T / 2) (appendix)."""
        out = self.inverse(thrust)
        rpm = float(out["rpm"])
        vtip = rpm * RPM_TO_RAD_S * self.blade.radius
        ct = thrust / (self.blade.rho * math.pi * self.blade.radius**2 * vtip**2)
        return {"rpm": rpm, "ct": ct, "lambda_h": math.sqrt(ct / 2.0)}


# --------------------------------------------------------------------------- benchmark
@njit(cache=True)
def _bench_loop(rp, rtab, n):
    acc = 0.0
    for j in range(n):
        # deterministic spread of conditions: thrust 0.5..3.5 N, vz -5..5 m/s
        a = (j * 0.6180339887498949) % 1.0
        c = (j * 0.7548776662466927) % 1.0
        w, _, _, _, _ = rotor_speed(rp, rtab, 0.5 + 3.0 * a, -5.0 + 10.0 * c)
        acc += w
    return acc


@njit(cache=True)
def _bench_solve_loop(rp, rtab, n, out, vrel):
    acc = 0.0
    for j in range(n):
        a = (j * 0.6180339887498949) % 1.0
        c = (j * 0.7548776662466927) % 1.0
        vrel[0] = 15.0 * a
        vrel[2] = -3.0 + 6.0 * c
        radial_inflow_solve(rp, rtab, 6.0 + 2.0 * a, 0.02 * (c - 0.5), 0.02 * (a - 0.5), 0.002 * (c - 0.5), vrel, 1.0, out)
        acc += out[0]
    return acc


def bench_inverse(n: int = 200_000, aero_spec=None) -> float:
    """Seconds per single-rotor inverse solve (thrust -> rpm), amortised over ``n`` in a compiled loop.

    Conditions cycle through thrust 0.5..3.5 N and vz -5..5 m/s on the
    paper's rotor. Compilation and the table build are excluded (warm-up call).
    """
    rp, rtab, _ = full_params(aero_spec if aero_spec is not None else _default_aero())
    _bench_loop(rp, rtab, 10)
    t0 = time.perf_counter()
    _bench_loop(rp, rtab, n)
    return (time.perf_counter() - t0) / n


def bench_solve(n: int = 50_000, aero_spec=None) -> float:
    """Seconds per full 4-step solve (:func:`radial_inflow_solve`, all four rotors), amortised."""
    rp, rtab, _ = full_params(aero_spec if aero_spec is not None else _default_aero())
    out = np.zeros(17)
    vrel = np.zeros(3)
    _bench_solve_loop(rp, rtab, 10, out, vrel)
    t0 = time.perf_counter()
    _bench_solve_loop(rp, rtab, n, out, vrel)
    return (time.perf_counter() - t0) / n


def _default_aero():
    from quadrun.spec.schema import AeroSpec

    return AeroSpec(model="radial_inflow")
