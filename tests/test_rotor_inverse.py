"""Inverse (thrust -> rpm) of the radial-inflow model and the paper's 4-step procedure (Sec. V.B)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadrun.rotor import build_rotor
from quadrun.rotor import radial_inflow as ri
from quadrun.rotor.kernel import ROTOR_OUT_SIZE, ROTOR_RADIAL_INFLOW, rotor_solve
from quadrun.rotor.mixer import mixer_forward
from quadrun.spec.schema import AeroSpec, VehicleSpec

RPM = 60.0 / (2.0 * math.pi)
MG = 0.69 * 9.81


@pytest.fixture(scope="module", params=["paper", "reference"])
def rotor(request):
    return ri.RadialInflowRotor(AeroSpec(formulation=request.param))


def _pack(form="paper"):
    return build_rotor(AeroSpec(model="radial_inflow", formulation=form), VehicleSpec())


def _solve(pack, cmd, vrel):
    out = np.zeros(ROTOR_OUT_SIZE)
    rotor_solve(pack.kind, pack.rp, pack.rtab, cmd[0], cmd[1], cmd[2], cmd[3], np.asarray(vrel, dtype=float), 1e3, out)
    return out


# --------------------------------------------------------------------------- single rotor
def test_table_inverse_agrees_with_newton_and_declines_where_it_must(rotor):
    """rotor_speed_table (step 2 of the loop) against the Newton inverse rotor_speed.

    Where the inverse table has a value, w, C_T and lambda_0 agree with Newton's (whose own tolerance
    on T is 1e-13 relative) within 3e-12 relative: the table is built to INVERSE_TOL = 1e-12 against
    the exact inversion of the forward table, and Newton's root is within 1e-13 of that inversion;
    3x leaves room for the check points of the build being samples. Over the flight envelope
    (0.2..4 N, |vz| <= 5 m/s) it has a value for the paper's formulation everywhere; it declines
    (w = -1, the loop then runs Newton) for T <= 0, NaN, a speed beyond [w_min, w_max] and |zeta| > 4.
    """
    rng = np.random.default_rng(14)
    kk = rotor.rp[6] * math.pi * rotor.rp[5] ** 4
    thrusts = rng.uniform(0.2, 4.0, 3000)
    speeds = rng.uniform(-5.0, 5.0, 3000)
    used = 0
    for t, vz in zip(thrusts, speeds):
        got = ri.rotor_speed_table(rotor.rp, rotor.rtab, t, vz, kk)
        if got[0] < 0.0:
            continue
        used += 1
        want = ri.rotor_speed(rotor.rp, rotor.rtab, t, vz)
        assert want[4] == 0.0 and got[4] == 0.0
        for i in range(4):
            assert got[i] == pytest.approx(want[i], rel=3e-12, abs=1e-15), (t, vz, i)
    if rotor.formulation == "paper":
        assert used == thrusts.size
    else:
        assert used > 0.7 * thrusts.size  # holes where the reference formulation's curve has near-kinks
    w_min, w_max = rotor.rp[3], rotor.rp[4]
    for t, vz in [(0.0, 0.0), (-1.0, 0.0), (np.nan, 0.0), (1e3, 0.0), (1e-9, 0.0), (0.05, 30.0), (2.0, -40.0)]:
        assert ri.rotor_speed_table(rotor.rp, rotor.rtab, t, vz, kk)[0] == -1.0, (t, vz)
    assert kk * w_min**2 * rotor.rp[ri.P_CT0] > 1e-9 and kk * w_max**2 * rotor.rp[ri.P_CT0] < 1e3


def test_round_trip_over_the_envelope(rotor):
    """forward(inverse(T)) = T over thrust 0.2..4 N, vz -8..8 m/s, vx 0..20 m/s (the issue's bar 1e-6)."""
    t, vz, vx = np.meshgrid(np.linspace(0.2, 4.0, 20), np.linspace(-8.0, 8.0, 17), np.linspace(0.0, 20.0, 6), indexing="ij")
    inv = rotor.inverse(t, vx, 0.0, vz)
    assert np.all(np.isfinite(inv["rpm"])) and np.all(np.isfinite(inv["torque_Nm"]))
    assert not inv["saturated"].any()  # every point is reachable within 100..20000 rpm (measured 1870..17770 rpm)
    back = rotor.forward(inv["rpm"], vx, 0.0, vz)  # the direct solve, not the table
    assert np.max(np.abs(back["thrust_N"] / t - 1.0)) < 1e-6  # the bar; measured 1e-14 (polished against the direct solve)
    np.testing.assert_allclose(back["torque_Nm"], inv["torque_Nm"], rtol=1e-9)


def test_kernel_inverse_is_exact_on_the_table(rotor):
    """What the simulation uses: rotor_speed solves rho pi R^4 w^2 C_T,table(lambda_c) = T to ~1e-13."""
    k4 = 1.15 * math.pi * 0.0762**4
    rng = np.random.default_rng(3)
    for t, vz in zip(rng.uniform(0.2, 4.0, 300), rng.uniform(-8.0, 8.0, 300)):
        w, ct, lm, lc, sat = ri.rotor_speed(rotor.rp, rotor.rtab, t, vz)
        assert sat == 0.0
        assert lc == pytest.approx(-vz / (w * 0.0762), rel=1e-15)
        assert ri.ct_lookup(rotor.rp, rotor.rtab, lc)[0] == ct
        assert k4 * w * w * ct == pytest.approx(t, rel=1e-12)  # Newton stops at 1e-13 relative
    # against the direct solve the kernel is as good as the table (test_rotor_table)
    inv = rotor.inverse(np.array([0.5, 1.7, 3.5]), 5.0, 0.0, np.array([-6.0, 0.0, 6.0]), polish=False)
    back = rotor.forward(inv["rpm"], 5.0, 0.0, np.array([-6.0, 0.0, 6.0]))["thrust_N"]
    assert np.max(np.abs(back / np.array([0.5, 1.7, 3.5]) - 1)) < (1e-8 if rotor.formulation == "paper" else 3e-4)


def test_saturation_is_flagged(rotor):
    inv = rotor.inverse(np.array([50.0, 0.0, 1.7, 1e-6]), 0.0, 0.0, np.array([0.0, 0.0, -60.0, 0.0]))
    # 50 N: beyond 20000 rpm; 0 N: nothing below rpm_min; 1.7 N in a 60 m/s climb: out of reach;
    # 1e-6 N in hover: 100 rpm already gives 1.6e-4 N
    np.testing.assert_array_equal(inv["saturated"], [True, True, True, True])
    np.testing.assert_array_equal(inv["rpm"], [20000.0, 100.0, 20000.0, 100.0])
    assert np.all(np.isfinite(inv["power_W"]))
    # a thrust just inside the range is not flagged
    tmax = rotor.forward(20000.0, 0.0, 0.0, 0.0)["thrust_N"]
    ok = rotor.inverse(tmax * (1 - 1e-6))
    assert not ok["saturated"] and ok["rpm"] < 20000.0


def test_kernel_inverse_never_nan(rotor):
    """Extreme and invalid inputs (negative thrust, 60 m/s flows) give finite speeds within the bounds."""
    rng = np.random.default_rng(11)
    wmin, wmax = rotor.rp[3], rotor.rp[4]
    for t, vz in zip(rng.uniform(-5.0, 60.0, 400), rng.uniform(-60.0, 60.0, 400)):
        w, ct, lm, lc, sat = ri.rotor_speed(rotor.rp, rotor.rtab, t, vz)
        assert math.isfinite(w) and math.isfinite(ct) and math.isfinite(lm)
        assert wmin <= w <= wmax
        if wmin < w < wmax:
            assert sat == 0.0


# --------------------------------------------------------------------------- 4-step procedure
@pytest.mark.parametrize("form", ["paper", "reference"])
def test_four_step_in_still_air_is_exact(form):
    """At vrel = 0, lambda_c = mu = 0 for every speed: b_i, k_i are the constants rho pi R^4 C_T(0),
    rho pi R^5 C_P(0), so step 3 solves the mixer exactly and the loads equal the command."""
    pack = _pack(form)
    for cmd in [(MG, 0.0, 0.0, 0.0), (7.2, 0.06, -0.04, 0.003), (5.0, -0.2, 0.1, -0.01)]:
        out = _solve(pack, cmd, (0.0, 0.0, 0.0))
        got = np.zeros(4)
        mixer_forward(*out[4:12], 0.225, got)
        np.testing.assert_allclose(got, cmd, rtol=1e-9, atol=1e-12)  # Newton 1e-13 + mixer rounding
        assert out[16] == 0.0
        assert out[12] == pytest.approx(np.sum(out[8:12] * out[0:4]), rel=1e-14)


def test_four_step_hover_equals_single_rotor_inverse():
    pack = _pack()
    out = _solve(pack, (MG, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    single = ri.RadialInflowRotor(AeroSpec()).inverse(MG / 4)
    np.testing.assert_allclose(out[0:4] * RPM, float(single["rpm"]), rtol=1e-9)  # table vs polished direct: 4e-10
    np.testing.assert_allclose(out[4:8], MG / 4, rtol=1e-12)
    np.testing.assert_allclose(out[12], 4 * float(single["power_W"]), rtol=1e-8)
    assert out[15] == pytest.approx(0.0)  # lambda_c / lambda_h in hover


def test_four_step_in_forward_flight_is_close_to_the_command():
    """With inflow the one-pass procedure is approximate (b_i, k_i change between steps 2 and 4).

    Measured at 15 m/s and 1 m/s climb: thrust -2e-6, roll +0.05 %, pitch -0.05 %,
    yaw +9.7 % relative (the reaction torques are small differences of large terms).
    The bounds are about twice these.
    """
    pack = _pack()
    cmd = (6.77, 0.05, -0.03, 0.002)
    out = _solve(pack, cmd, (15.0, 0.0, -1.0))
    got = np.zeros(4)
    mixer_forward(*out[4:12], 0.225, got)
    assert got[0] == pytest.approx(cmd[0], rel=1e-5)
    assert got[1] == pytest.approx(cmd[1], rel=2e-3)
    assert got[2] == pytest.approx(cmd[2], rel=2e-3)
    assert got[3] == pytest.approx(cmd[3], rel=0.2)
    assert out[16] == 0.0
    # Cruise at the same thrust needs a higher rpm than hover (paper Fig. 'Rotor RPM prediction'):
    # pitched nose-down by ~6 deg at 15 m/s the rotor sees vz_B = -15 sin(6 deg) = -1.5 m/s,
    # more inflow, lower Cl. (The paper's explanation; the static model keeps the hover rpm.)
    hover = _solve(pack, (6.77, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    cruise = _solve(pack, (6.77, 0.0, 0.0, 0.0), (15.0, 0.0, -1.5))
    assert cruise[0] > 1.02 * hover[0]  # measured +3.1 %


def test_four_step_diagnostics():
    pack = _pack()
    assert pack.kind == ROTOR_RADIAL_INFLOW
    vrel = (6.0, -8.0, -2.0)
    out = _solve(pack, (MG, 0.0, 0.0, 0.0), vrel)
    vtip = out[0] * 0.0762
    assert out[13] == pytest.approx(10.0 / vtip, rel=1e-14)  # mu = |(vx, vy)| / V_tip
    assert out[14] == pytest.approx(2.0 / vtip, rel=1e-14)  # lambda_c = -vz / V_tip (climb > 0)
    ct = out[4] / (1.15 * math.pi * 0.0762**2 * vtip**2)
    assert out[15] == pytest.approx(out[14] / math.sqrt(ct / 2), rel=1e-12)


def test_four_step_saturation_and_extremes():
    pack = _pack()
    wmin, wmax = pack.rp[3], pack.rp[4]
    # more thrust than 20000 rpm can give
    out = _solve(pack, (40.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert out[16] == 1.0 and np.allclose(out[0:4], wmax)
    # a roll command tau_x = l (T4 - T2) that needs a negative w^2 on rotor 4: clamped at w_min and flagged
    out = _solve(pack, (MG, -1.5, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert out[16] == 1.0 and out[3] == pytest.approx(wmin, rel=1e-15)
    assert np.all(np.isfinite(out))
    # random extreme commands and flows: never NaN, speeds within bounds
    rng = np.random.default_rng(5)
    for _ in range(300):
        cmd = (rng.uniform(-5, 60), rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-0.5, 0.5))
        out = _solve(pack, cmd, rng.uniform(-50, 50, 3))
        assert np.all(np.isfinite(out[:13]))
        assert np.all((out[0:4] >= wmin * (1 - 1e-15)) & (out[0:4] <= wmax * (1 + 1e-15)))


def test_bench_helpers_run():
    """Smoke test only (timing belongs to `quadrun bench`, never to tests)."""
    assert ri.bench_inverse(n=200) > 0.0
    assert ri.bench_solve(n=50) > 0.0
