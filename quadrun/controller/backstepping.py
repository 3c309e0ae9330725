"""Position loop, command filter and backstepping attitude law (paper Sec. IV.B).

Controller states (entries 12..20 of the loop's state vector)::

    12:15 X1   filtered attitude command (phi, theta, psi), rad
    15:18 X2   its rate, rad/s
    18:21 int  integral of the position error, m s

1. Position loop (paper Eqs. 14-15, with a small integral term as in the
   authors' Simulink model)::

       U = r_c'' + Kd (v_c - v) + Kp (r_c - r) + Ki int (r_c - r)

2. Thrust and attitude command from U (Zuo 2010): the vehicle must produce
   m (U - g e3) = -T z_b + D(T, z_b), D the lumped drag in the rotor plane,
   D = -c_bar T (I - z_b z_b^T) V_a, where V_a is the velocity the controller
   believes it has relative to the air (``drag_compensation``: its ground
   velocity -- wind unknown; the true air velocity; or zero). With
   A = m (g e3 - U) this is A = T z_b + c_bar T (I - z_b z_b^T) V_a, whose
   thrust solves the scalar equation T |A - c_bar T V_a| + c_bar T (A . V_a)
   = |A|^2 (Newton from T = |A|), and z_b = (A - c_bar T V_a)/|...|. With the
   commanded yaw psi_c, phi_c = asin(zx sin psi_c - zy cos psi_c) and
   theta_c = atan2(zx cos psi_c + zy sin psi_c, zz) (3-2-1 Euler angles).
   The thrust uses the present plan; the attitude, which the vehicle reaches
   only after the command filter's delay, the plan ``preview_s`` ahead: its
   acceleration r_c''(t + p) in U and, in the drag, the velocity expected by
   then, V_a + v_c(t + p) - v_c(t) (without it the drag of the speed gained
   meanwhile goes uncompensated: 0.088 m of tracking error on the paper's
   straight path in still air, 0.011 m with it; docs/flight-phases.md).
3. Command filter (second order, critically damped, bandwidth Lambda), giving
   the filtered command and its first two derivatives::

       X1' = X2,   X2' = -2 Lambda X2 - Lambda^2 (X1 - Theta_c)

4. Backstepping attitude law. With e1 = X1 - Theta, Theta' = W(Theta) Omega,
   the virtual rate Omega_d = W^-1 (X2 + Gamma1 e1), e2 = Omega_d - Omega,
   the torque::

       tau = Omega x (I Omega) + I (Omega_d' + Tbar e2 + Gamma2 W^T e1)

   gives e1' = -Gamma1 e1 + W e2 and e2' = -Tbar e2 - Gamma2 W^T e1, so
   V = |e1|^2 / 2 + e2^T Gamma2^-1 e2 / 2 has V' = -e1^T Gamma1 e1
   - e2^T Tbar Gamma2^-1 e2 < 0: the filtered command is tracked exactly
   once the errors have decayed. Omega_d' is computed analytically (X2' and
   the derivative of W^-1). The gains are the authors' (Main_run.m): Tbar 15,
   Gamma1 3, Gamma2 0.1, Lambda 10. The rotor gyroscopic moment is not
   compensated (it is below 1e-4 N m for this vehicle).

``ctrl`` parameter array (float64)::

    0:3 Kp   3:6 Kd   6:9 Ki   9:12 Tbar   12:15 Gamma1   15:18 Gamma2
    18:21 Lambda   21 drag mode (0 none, 1 ground, 2 air)   22 max tilt, rad
    23 cos(max tilt)   24 sin(max tilt)   (computed once, by the compiled cos and sin the loop would use)
"""

from __future__ import annotations

import numpy as np
from quadrun.jit import njit

CTRL_SIZE = 25
THRUST_NEWTON_MAXIT = 8  # iterations of thrust_axis (it converges in 3-4)
N_CTRL_STATE = 9
DRAG_MODES = {"none": 0.0, "ground": 1.0, "air": 2.0}


@njit(cache=True)
def sin_cos(a):
    """Elementwise sin and cos of ``a`` by the compiled functions the loop uses (NumPy's own may differ in the last bit)."""
    s = np.empty_like(a)
    c = np.empty_like(a)
    for i in range(a.shape[0]):
        s[i] = np.sin(a[i])
        c[i] = np.cos(a[i])
    return s, c


def controller_params(ctrl_spec) -> np.ndarray:
    c = ctrl_spec
    tilt = np.deg2rad(c.max_tilt_deg)
    sin_tilt, cos_tilt = sin_cos(np.array([tilt]))
    return np.array(
        [*c.Kp, *c.Kd, *c.Ki, *c.Tbar, *c.Gamma1, *c.Gamma2, *c.Lambda, DRAG_MODES[c.drag_compensation], tilt,
         cos_tilt[0], sin_tilt[0]],
        dtype=np.float64,
    )


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def _thrust_newton_step(thrust, ax, ay, az, vx, vy, vz, cbar, adv, v2, a2):
    """One Newton step of :func:`thrust_axis`'s scalar equation: ``(new T, step)``."""
    fx = ax - cbar * thrust * vx
    fy = ay - cbar * thrust * vy
    fz = az - cbar * thrust * vz
    n = np.sqrt(fx * fx + fy * fy + fz * fz)
    h = thrust * n + cbar * thrust * adv - a2
    dn = (cbar * cbar * thrust * v2 - cbar * adv) / n
    step = h / (n + thrust * dn + cbar * adv)
    return thrust - step, step


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def _thrust_direction(ax, ay, az, cbar, thrust, vx, vy, vz, drag):
    """Unit body-z axis z_b = (A - c_bar T va) / |A - c_bar T va| at thrust T (A / |A| without drag)."""
    if drag:
        fx = ax - cbar * thrust * vx
        fy = ay - cbar * thrust * vy
        fz = az - cbar * thrust * vz
    else:
        fx, fy, fz = ax, ay, az
    n = np.sqrt(fx * fx + fy * fy + fz * fz)
    return fx / n, fy / n, fz / n


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def thrust_axis(ax, ay, az, cbar, va, drag_on, out):
    """Thrust T and unit body-z axis z_b with T z_b + c_bar T (I - z_b z_b^T) va = A.

    Newton on the scalar equation T |A - c_bar T va| + c_bar T (A . va) = |A|^2
    from T = |A| (converges in 3-4 iterations for c_bar |va| < 1). Writes
    ``out[0] = T``, ``out[1:4] = z_b``.
    """
    a2 = ax * ax + ay * ay + az * az
    thrust = np.sqrt(a2)
    vx, vy, vz = va[0], va[1], va[2]
    drag = drag_on and cbar > 0.0
    if drag:
        adv = ax * vx + ay * vy + az * vz
        v2 = vx * vx + vy * vy + vz * vz
        for _ in range(THRUST_NEWTON_MAXIT):
            thrust, step = _thrust_newton_step(thrust, ax, ay, az, vx, vy, vz, cbar, adv, v2, a2)
            if abs(step) < 1e-12 * (1.0 + thrust):
                break
    out[0] = thrust
    out[1], out[2], out[3] = _thrust_direction(ax, ay, az, cbar, thrust, vx, vy, vz, drag)


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def thrust_pair(ax, ay, az, bx, by, bz, cbar, ux, uy, uz, wx, wy, wz, drag_on, out):
    """:func:`thrust_axis` for A = (ax, ay, az), va = u (its thrust only) and for B, va = w, in lock step.

    The two Newton iterations are independent; run together the CPU
    overlaps their chains of square roots and divisions. Each takes exactly
    :func:`thrust_axis`'s operations, so the results are the same bits.
    Writes ``out[0]`` = T(A), ``out[1]`` = T(B), ``out[2:5]`` = z_b(B).
    """
    a2 = ax * ax + ay * ay + az * az
    b2 = bx * bx + by * by + bz * bz
    ta = np.sqrt(a2)
    tb = np.sqrt(b2)
    drag = drag_on and cbar > 0.0
    if drag:
        adv = ax * ux + ay * uy + az * uz
        u2 = ux * ux + uy * uy + uz * uz
        bdv = bx * wx + by * wy + bz * wz
        w2 = wx * wx + wy * wy + wz * wz
        a_on = True
        b_on = True
        for _ in range(THRUST_NEWTON_MAXIT):
            if a_on:
                ta, sa = _thrust_newton_step(ta, ax, ay, az, ux, uy, uz, cbar, adv, u2, a2)
                a_on = not abs(sa) < 1e-12 * (1.0 + ta)
            if b_on:
                tb, sb = _thrust_newton_step(tb, bx, by, bz, wx, wy, wz, cbar, bdv, w2, b2)
                b_on = not abs(sb) < 1e-12 * (1.0 + tb)
            if not (a_on or b_on):
                break
    out[0] = ta
    out[1] = tb
    out[2], out[3], out[4] = _thrust_direction(bx, by, bz, cbar, tb, wx, wy, wz, drag)


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def position_control(ctrl, veh, x, ref, va, cmd, dx, scr):
    """Thrust (N) and attitude command from the position error.

    ``ref`` = (x, y, z, vx, vy, vz, ax, ay, az, psi, ax', ay', az', vx', vy',
    vz', sin psi, cos psi) planned, the primed ones the planned acceleration and velocity
    ``preview_s`` ahead (used for the attitude command only: the thrust acts
    at once, the attitude only through the command filter's delay
    2/Lambda). ``va`` = the velocity used for drag compensation; the
    attitude command compensates the drag at the velocity the plan expects
    by the time the attitude is reached, va + v_c' - v_c. Writes ``cmd[0] =
    T``, ``cmd[1:4] = (phi_c, theta_c, psi_c)`` and the integral-state
    derivative ``dx[18:21]``; ``scr``: at least 5 floats.
    """
    m = veh[0]
    g = veh[1]
    cbar = veh[7]
    drag_on = ctrl[21] > 0.0
    fb0 = 0.0
    fb1 = 0.0
    fb2 = 0.0
    for i in range(3):
        e = ref[i] - x[i]
        fb = ctrl[3 + i] * (ref[3 + i] - x[3 + i]) + ctrl[i] * e + ctrl[6 + i] * x[18 + i]
        dx[18 + i] = e
        if i == 0:
            fb0 = fb
        elif i == 1:
            fb1 = fb
        else:
            fb2 = fb
    # thrust from the present plan; attitude from the previewed plan, drag at the velocity the plan expects
    # by then (the two solves in lock step)
    thrust_pair(-m * (ref[6] + fb0), -m * (ref[7] + fb1), m * (g - ref[8] - fb2),
                -m * (ref[10] + fb0), -m * (ref[11] + fb1), m * (g - ref[12] - fb2), cbar, va[0], va[1], va[2],
                va[0] + ref[13] - ref[3], va[1] + ref[14] - ref[4], va[2] + ref[15] - ref[5], drag_on, scr)
    thrust = scr[0]
    zx, zy, zz = scr[2], scr[3], scr[4]
    # tilt limit: keep the horizontal direction, cap the angle from vertical
    zh = np.sqrt(zx * zx + zy * zy)
    if zz < ctrl[23]:  # cos(max tilt)
        zz = ctrl[23]
        sc = ctrl[24] / max(zh, 1e-12)
        zx *= sc
        zy *= sc
    psi = ref[9]
    sps, cps = ref[16], ref[17]  # sin, cos of psi (quadrun.sim.run.path_tables)
    cmd[0] = thrust
    cmd[1] = np.arcsin(min(1.0, max(-1.0, zx * sps - zy * cps)))
    cmd[2] = np.arctan2(zx * cps + zy * sps, zz)
    cmd[3] = psi


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def attitude_control(ctrl, veh, x, cmd, tau, dx, scr):
    """Body torques (N m) tracking the filtered attitude command (backstepping).

    Writes ``tau[0:3]`` and the command-filter derivatives ``dx[12:18]``;
    ``scr`` is scratch space of at least 12 floats (no allocation per call).
    """
    attitude_control_trig(ctrl, veh, x, cmd, tau, dx, scr, np.sin(x[6]), np.cos(x[6]), np.sin(x[7]), np.cos(x[7]))


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def attitude_control_trig(ctrl, veh, x, cmd, tau, dx, scr, sph, cph, sth, cth):
    """:func:`attitude_control` given sin and cos of the roll and pitch angles x[6], x[7] (the loop has them)."""
    ix, iy, iz = veh[3], veh[4], veh[5]
    p, q, r = x[9], x[10], x[11]
    tth = sth / cth
    # Theta' = W Omega
    th_d0 = p + (q * sph + r * cph) * tth
    th_d1 = q * cph - r * sph
    th_d2 = (q * sph + r * cph) / cth
    e1 = scr[0:3]
    xdd = scr[3:6]
    vd = scr[6:9]  # Theta_d' = X2 + Gamma1 e1
    vdd = scr[9:12]  # its derivative
    thd = (th_d0, th_d1, th_d2)
    for i in range(3):
        lam = ctrl[18 + i]
        xdd[i] = -2.0 * lam * x[15 + i] - lam * lam * (x[12 + i] - cmd[1 + i])
        dx[12 + i] = x[15 + i]
        dx[15 + i] = xdd[i]
        err = x[12 + i] - x[6 + i]
        if i == 2:  # wrap the yaw error to [-pi, pi]
            err = (err + np.pi) % (2.0 * np.pi) - np.pi
        e1[i] = err
        g1 = ctrl[12 + i]
        vd[i] = x[15 + i] + g1 * err
        vdd[i] = xdd[i] + g1 * (x[15 + i] - thd[i])
    # Omega_d = W^-1 vd, W^-1 = [[1, 0, -sth], [0, cph, sph cth], [0, -sph, cph cth]]
    od0 = vd[0] - sth * vd[2]
    od1 = cph * vd[1] + sph * cth * vd[2]
    od2 = -sph * vd[1] + cph * cth * vd[2]
    # d/dt W^-1 with phi' = th_d0, theta' = th_d1
    pd, tdot = th_d0, th_d1
    odd0 = vdd[0] - sth * vdd[2] - cth * tdot * vd[2]
    odd1 = cph * vdd[1] + sph * cth * vdd[2] - sph * pd * vd[1] + (cph * cth * pd - sph * sth * tdot) * vd[2]
    odd2 = -sph * vdd[1] + cph * cth * vdd[2] - cph * pd * vd[1] + (-sph * cth * pd - cph * sth * tdot) * vd[2]
    e20 = od0 - p
    e21 = od1 - q
    e22 = od2 - r
    # W^T e1, W = [[1, sph tth, cph tth], [0, cph, -sph], [0, sph/cth, cph/cth]]
    wt0 = e1[0]
    wt1 = sph * tth * e1[0] + cph * e1[1] + sph / cth * e1[2]
    wt2 = cph * tth * e1[0] - sph * e1[1] + cph / cth * e1[2]
    # Omega x (I Omega)
    gx = q * iz * r - r * iy * q
    gy = r * ix * p - p * iz * r
    gz = p * iy * q - q * ix * p
    tau[0] = gx + ix * (odd0 + ctrl[9] * e20 + ctrl[15] * wt0)
    tau[1] = gy + iy * (odd1 + ctrl[10] * e21 + ctrl[16] * wt1)
    tau[2] = gz + iz * (odd2 + ctrl[11] * e22 + ctrl[17] * wt2)
