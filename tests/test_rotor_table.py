"""The C_T(lambda_c) table of the compiled loop against the direct BEMT solve."""

from __future__ import annotations

import numpy as np
import pytest

import quadrun.rotor  # noqa: F401
from quadrun.rotor import radial_inflow as ri
from quadrun.spec.schema import AeroSpec


@pytest.fixture(scope="module", params=["paper", "reference"])
def rotor(request):
    return ri.RadialInflowRotor(AeroSpec(formulation=request.param))


def _errors(rot, lam):
    d = np.array([ri.ct_direct(rot.rp, x) for x in lam])
    t = np.array([ri.ct_lookup(rot.rp, rot.rtab, x) for x in lam])
    ct0 = rot.rp[ri.P_CT0]
    scale = np.maximum(np.abs(d[:, 0]), ct0)  # relative to |C_T|, or to the hover C_T where C_T crosses zero
    return (
        np.max(np.abs(t[:, 0] - d[:, 0]) / scale),
        np.max(np.abs(t[:, 1] - d[:, 1]) / np.maximum(np.abs(d[:, 1]), 0.01)),
        np.max(np.abs(t[:, 2] - d[:, 2]) / d[:, 2]),
    )


def _samples():
    rng = np.random.default_rng(7)
    u0, du = ri.table_axis()
    mid = ri.TABLE_SCALE * np.sinh(u0 + (np.arange(ri.TABLE_NODES - 1) + 0.5) * du)  # worst case of Hermite: mid-cells
    mid = mid[np.abs(mid) < 2.0]
    return np.concatenate([
        rng.uniform(-0.3, 0.3, 600),  # flight envelope (hover lambda_h ~ 0.08, |vz| <= 8 m/s)
        rng.uniform(-3.0, 3.0, 300),
        rng.uniform(-100.0, 100.0, 200),  # down to rpm_min in steep climb / descent
        mid[:: max(1, mid.size // 400)],
    ])


def test_table_error_bound(rotor):
    ct_err, dct_err, lam_err = _errors(rotor, _samples())
    if rotor.formulation == "paper":
        # Smooth C_T (converged loss factor): cubic Hermite error ~ du^4 C_T''''/384.
        # Measured 4e-10 in C_T, 6e-8 in dC_T/dlambda_c, 3e-11 in lambda_0; the
        # bounds leave a factor ~25 and are far below anything the flight sees
        # (1e-8 of thrust is 1e-8 N of 1.7 N).
        assert ct_err < 1e-8
        assert dct_err < 2e-6
        assert lam_err < 1e-9
    else:
        # The authors' 1e-3 loss-factor stop makes C_T jump by up to ~1e-4 where
        # a station's iteration count changes; no interpolant does better than
        # the jumps. Measured 7e-5 (C_T), 1.5e-4 (lambda_0); see also
        # test_reference_ct_has_jumps.
        assert ct_err < 2e-4
        assert lam_err < 5e-4


def test_reference_ct_has_jumps():
    """Why the reference table is coarser: its direct C_T is itself discontinuous at the 1e-4 level."""
    lam = np.linspace(0.18, 0.19, 2001)  # spacing 5e-6
    steps = {}
    for form in ("paper", "reference"):
        blade = ri.bemt_rotor(AeroSpec(formulation=form))
        ct = np.array([blade.ct(x)[0] for x in lam])
        steps[form] = np.max(np.abs(np.diff(ct, 2))) / blade.ct(0.0)[0]  # relative to the hover C_T
    # smooth: second differences h^2 C_T'' ~ 3e-12 plus the 1e-12 loss-factor
    # stop's noise; measured 4.4e-10
    assert steps["paper"] < 1e-8
    assert steps["reference"] > 1e-5  # measured 4e-5: a jump (as large as the first differences), not curvature


def test_table_nodes_are_exact(rotor):
    """lambda_c = 0 is a node; node values are the direct solve to rounding."""
    ct0 = rotor.blade.ct(0.0)
    look = ri.ct_lookup(rotor.rp, rotor.rtab, 0.0)
    assert look[0] == pytest.approx(ct0[0], rel=1e-14)
    assert look[1] == pytest.approx(ct0[1], rel=1e-12)
    assert rotor.rp[ri.P_CT0] == ct0[0]


def test_beyond_the_table_uses_the_direct_solve(rotor):
    for lam_c in (-250.0, 180.0):
        assert ri.ct_lookup(rotor.rp, rotor.rtab, lam_c) == pytest.approx(ri.ct_direct(rotor.rp, lam_c), rel=1e-15)
    # and the edge of the table is continuous with it (smooth case: Hermite error only)
    edge = ri.TABLE_LAMC_MAX * (1 - 1e-12)
    a = ri.ct_lookup(rotor.rp, rotor.rtab, edge)[0]
    b = ri.ct_direct(rotor.rp, edge)[0]
    assert a == pytest.approx(b, rel=1e-8 if rotor.formulation == "paper" else 2e-4)


def test_table_is_memoised_per_blade():
    blade = ri.bemt_rotor(AeroSpec())
    t1 = ri.build_table(blade)
    hits = ri._table_cached.cache_info().hits
    t2 = ri.build_table(blade)
    assert ri._table_cached.cache_info().hits == hits + 1
    np.testing.assert_array_equal(t1, t2)
    t1[0, 0] = 123.0  # callers get their own copy
    assert ri.build_table(blade)[0, 0] != 123.0
    other = ri.bemt_rotor(AeroSpec(formulation="reference"))
    assert not np.array_equal(ri.build_table(other), t2)


def test_forward_rows_are_the_forward_table_alone():
    """The inverse rows appended to the table leave the forward rows as a table built on its own would be.

    (A fill that took the array's length for the table's once put the empirical model's one-sided
    derivatives at lambda_c = 0 into the wrong row.)
    """
    from quadrun import rotor as _  # noqa: F401

    for spec in (AeroSpec(), AeroSpec(descent_model="empirical"), AeroSpec(formulation="reference")):
        blade = ri.bemt_rotor(spec)
        tab = ri.build_table(blade)
        alone = np.empty((ri.TABLE_NODES, ri.TABLE_COLUMNS))
        u0, du = ri.table_axis()
        args = (u0, du, ri.TABLE_SCALE, blade.r, blade.theta, blade.c_over_r, blade.sigma, blade.cl_alpha,
                float(blade.blades), blade.reference, blade.start, blade.hub, blade.tol, ri.bemt.LOSS_MAXIT, alone)
        ri._fill_table(*args)
        if blade.empirical:
            ri._fill_table_empirical(*args)
        np.testing.assert_array_equal(tab[:ri.TABLE_NODES], alone)
        assert tab.shape == (ri.TABLE_NODES + ri.INVERSE_NODES, ri.TABLE_COLUMNS)


@pytest.mark.parametrize("descent", ["momentum", "empirical"])
def test_inverse_table_against_an_independent_inversion(rotor, descent):
    """C_T and lambda_0 read off the inverse table at random zeta against scipy's brentq on
    zeta(lambda_c) = lambda_c / sqrt(C_T(lambda_c)) over the forward table.

    Bound 2e-12 relative (lambda_0 relative to max(|lambda_0|, lambda_h)): the build checks 1e-12 at
    three points per cell; between them the cubic's error is smooth, 2x covers the peak between
    check points. Where a cell holds no value the zeta is skipped; for the paper's momentum rotor
    every cell of |zeta| <= 4 holds one.
    """
    from scipy.optimize import brentq

    rot = ri.RadialInflowRotor(AeroSpec(formulation=rotor.formulation, descent_model=descent))
    rp, tab = rot.rp, rot.rtab
    rng = np.random.default_rng(3)
    zs = np.concatenate([rng.uniform(-1.5, 1.5, 1500), rng.uniform(-4.0, 4.0, 500)])
    h = rp[ri.P_IDZ]
    checked = 0
    for z in zs:
        r, t = ri._inverse_cell(rp, z)
        c_h = ri._inverse_hermite(tab, r, t, h, 0)
        l_h = ri._inverse_hermite(tab, r, t, h, 2)
        if not np.isfinite(c_h):
            continue
        def f(x):
            return x / np.sqrt(ri.ct_lookup(rp, tab, x)[0]) - z

        if z == 0.0:
            lam = 0.0
        else:  # bracket on the branch through lambda_c = 0, grown outwards from it
            end = 0.01 if z > 0 else -0.01
            while f(end) * np.sign(z) < 0:
                end = min(end * 1.2, 0.198) if z > 0 else end * 1.2
            lam = brentq(f, min(0.0, end), max(0.0, end), xtol=1e-300, rtol=8.9e-16, maxiter=500)
        ct, _, lm = ri.ct_lookup(rp, tab, lam)
        assert abs(c_h - ct) <= 2e-12 * ct, (z, c_h, ct)
        assert abs(l_h - lm) <= 2e-12 * max(abs(lm), np.sqrt(ct / 2)), (z, l_h, lm)
        checked += 1
    if rotor.formulation == "paper" and descent == "momentum":
        assert checked == zs.size
    else:
        assert checked > 0.5 * zs.size
