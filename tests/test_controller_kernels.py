"""The loop's shared-work forms of the controller against the plain ones, bit for bit.

The loop computes the attitude's sines and cosines once per stage, solves
the two thrust-axis equations of the position loop in lock step and reads
cos/sin of the tilt limit and of the planned yaw from tables made before it
starts. Each must give exactly the bits of the form it replaces (same
operations in the same order, the same compiled sin and cos), or the
flights would change.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadrun.controller.backstepping import (
    attitude_control, attitude_control_trig, controller_params, sin_cos, thrust_axis, thrust_pair,
)
from quadrun.jit import njit
from quadrun.spec.schema import ControllerSpec


def _bits(a):
    return np.asarray(a, dtype=np.float64).view(np.uint64)


@njit(cache=False)
def _compiled_sin_cos_of(x):
    return np.sin(x), np.cos(x)  # what the loop computed per stage before the tables


def _compiled_sin_cos(a):
    pairs = np.array([_compiled_sin_cos_of(float(x)) for x in a])
    return pairs[:, 0], pairs[:, 1]


def test_yaw_and_tilt_tables_hold_the_loops_own_sin_and_cos():
    a = np.random.default_rng(1).uniform(-20.0, 20.0, 5000)
    s, c = sin_cos(a)
    s2, c2 = _compiled_sin_cos(a)
    np.testing.assert_array_equal(_bits(s), _bits(s2))
    np.testing.assert_array_equal(_bits(c), _bits(c2))
    ctrl = controller_params(ControllerSpec())
    cs = _compiled_sin_cos_of(float(ctrl[22]))
    assert _bits(ctrl[23]) == _bits(cs[1]) and _bits(ctrl[24]) == _bits(cs[0])
    assert ctrl[23] == pytest.approx(np.cos(ctrl[22]), rel=1e-15)


@pytest.mark.parametrize("drag_on", [True, False])
def test_thrust_pair_is_two_thrust_axis_calls(drag_on):
    rng = np.random.default_rng(2)
    out = np.zeros(5)
    one = np.zeros(4)
    two = np.zeros(4)
    for _ in range(2000):
        a = rng.normal(0.0, 3.0, 3) + [0.0, 0.0, -6.8]
        b = rng.normal(0.0, 3.0, 3) + [0.0, 0.0, -6.8]
        u = rng.normal(0.0, 6.0, 3)
        w = rng.normal(0.0, 6.0, 3)
        cbar = rng.uniform(0.0, 0.08)
        thrust_pair(a[0], a[1], a[2], b[0], b[1], b[2], cbar, u[0], u[1], u[2], w[0], w[1], w[2], drag_on, out)
        thrust_axis(a[0], a[1], a[2], cbar, u, drag_on, one)
        thrust_axis(b[0], b[1], b[2], cbar, w, drag_on, two)
        assert _bits(out[0]) == _bits(one[0])
        np.testing.assert_array_equal(_bits(out[1:5]), _bits(two))


def test_attitude_law_given_its_sines_is_the_attitude_law():
    rng = np.random.default_rng(3)
    ctrl = controller_params(ControllerSpec())
    veh = np.array([0.69, 9.81, 0.225, 0.0469, 0.0358, 0.101, 3.357e-5, 0.01])
    for _ in range(500):
        x = rng.normal(0.0, 0.3, 25)
        cmd = rng.normal(0.0, 0.2, 4)
        tau_a, tau_b = np.zeros(3), np.zeros(3)
        dx_a, dx_b = np.zeros(25), np.zeros(25)
        attitude_control(ctrl, veh, x, cmd, tau_a, dx_a, np.zeros(12))
        s = _compiled_sin_cos(x[6:8])
        attitude_control_trig(ctrl, veh, x, cmd, tau_b, dx_b, np.zeros(12), s[0][0], s[1][0], s[0][1], s[1][1])
        np.testing.assert_array_equal(_bits(tau_a), _bits(tau_b))
        np.testing.assert_array_equal(_bits(dx_a), _bits(dx_b))
