"""The compiled time-stepping loop: path -> controller -> rotor model -> vehicle <- wind.

Fixed-step classical RK4 (the authors' Simulink ode4) on the state vector
laid out in :mod:`quadrun.sim.state` (12 rigid-body states,
:mod:`quadrun.vehicle.dynamics`; 9 controller states,
:mod:`quadrun.controller.backstepping`; 4 rotor speeds). The controller and the rotor model
are evaluated at every stage (they are algebraic in the state, as in the
Simulink model); the wind is evaluated at every stage at the stage position;
stochastic wind state (turbulence filters) advances once per step.

Everything the loop touches is a plain array prepared before it starts:
the planned path sampled at half steps (row 2k is t_k, 2k+1 is t_k + dt/2;
columns x, y, z, vx, vy, vz, ax, ay, az, psi, the planned acceleration
and velocity ``controller.preview_s`` later, and sin psi, cos psi),
vehicle/controller/rotor/wind parameter arrays, the run's white noise and
the output record. No Python objects, allocation or file access per step.

Every step's record row is made in a scratch row, folded into the run's
metrics (:mod:`quadrun.sim.metrics`, from which the summary is built) and
copied into the output record only when it is kept (every ``every``-th
step; a summary-only run keeps none), so the record's size is the output's.
"""

from __future__ import annotations

import numpy as np
from quadrun.jit import njit

from quadrun.controller.backstepping import attitude_control_trig, position_control
from quadrun.rotor.kernel import ROTOR_OUT_SIZE, rotor_command, rotor_forward, rotor_solve
from quadrun.sim.columns import (
    C_ATT, C_CMD, C_DEV, C_MU, C_POS, C_POWER, C_REF, C_RPM, C_SAT, C_T, C_TAU, C_THRUST, C_VRS, C_WIND,
)
from quadrun.sim.metrics import update_metrics
from quadrun.sim.state import N_MOTOR, NX, X_ATT, X_MOTOR, X_POS, X_RATE, X_VEL
from quadrun.vehicle.dynamics import dcm_from_trig, rigid_body_derivatives_trig
from quadrun.vehicle.motor import motor_rate, motor_yaw_allocation, reaction_torque
from quadrun.vehicle.params import V_ARM, V_IR, V_MOTOR_SLEW, V_MOTOR_TAU
from quadrun.wind.kernel import wind_step, wind_velocity

# aux: what one derivative evaluation leaves for the record (and its scratch)
A_THRUST_CMD = 0   # commanded thrust, N
A_ANGLE_CMD = 1    # 3: commanded roll, pitch, yaw, rad
A_TAU_CMD = 4      # 3: commanded body torques, N m
A_WIND = 7         # 3: wind at the vehicle, inertial, m/s
A_VREL = 10        # 3: air-relative velocity, body frame, m/s
A_ROTOR = 13       # ROTOR_OUT_SIZE: rotor output (quadrun.rotor.kernel layout), at the actual speeds
A_TAU = 30         # 3: body torques the rotors produce, N m
A_THRUST = 33      # thrust the rotors produce, N
A_SCRATCH = 34     # 15 scratch floats: drag velocity 34:37, attitude law 37:49
A_ROTOR_CMD = 53   # 4: commanded rotor speeds, rad/s
A_POS_SCRATCH = 57  # 7 scratch floats of the position loop
N_AUX = 64
RAD_S_TO_RPM = 60.0 / (2.0 * np.pi)

# status codes
OK = 0
DIV_NAN = 1
DIV_TILT = 2
DIV_GROUND = 3
DIV_DEVIATION = 4
DIV_RATE = 5
STATUS_TEXT = {
    OK: "ok",
    DIV_NAN: "state became NaN/inf",
    DIV_TILT: "attitude beyond the tilt limit",
    DIV_GROUND: "below ground beyond the margin",
    DIV_DEVIATION: "runaway deviation from the path",
    DIV_RATE: "body rate beyond the limit",
}


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def derivatives(t, x, ref, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate, dx, aux, R):
    """State derivative at (t, x) for the planned ``ref`` row; fills ``aux`` (layout ``A_*`` above) for the record.

    ``R`` is 3x3 scratch for the DCM. With motor dynamics
    (``veh[V_MOTOR_TAU]`` > 0) the rotor inverse gives the commanded speeds,
    the loads come from the actual speeds (states ``X_MOTOR``) and the yaw
    torque includes the rotor-inertia reaction I_r dw_i/dt
    (:mod:`quadrun.vehicle.motor`); without, the commanded speeds are the
    actual ones (the paper's algebraic rotors).
    """
    # sines and cosines of the attitude, once per stage (the DCM, the attitude law and the Euler rates share them)
    sph = np.sin(x[X_ATT])
    cph = np.cos(x[X_ATT])
    sth = np.sin(x[X_ATT + 1])
    cth = np.cos(x[X_ATT + 1])
    dcm_from_trig(sph, cph, sth, cth, np.sin(x[X_ATT + 2]), np.cos(x[X_ATT + 2]), R)
    wind = aux[A_WIND:A_WIND + 3]
    wind_velocity(wkind, wp, wfields, wcoef, wprof, wstate, x[X_POS:X_POS + 3], t, wind)
    rx = x[X_VEL] - wind[0]
    ry = x[X_VEL + 1] - wind[1]
    rz = x[X_VEL + 2] - wind[2]
    vrel = aux[A_VREL:A_VREL + 3]
    vrel[0] = R[0, 0] * rx + R[0, 1] * ry + R[0, 2] * rz
    vrel[1] = R[1, 0] * rx + R[1, 1] * ry + R[1, 2] * rz
    vrel[2] = R[2, 0] * rx + R[2, 1] * ry + R[2, 2] * rz
    va = aux[A_SCRATCH:A_SCRATCH + 3]
    mode = ctrl[21]
    if mode == 2.0:
        va[0], va[1], va[2] = rx, ry, rz
    elif mode == 1.0:
        va[0], va[1], va[2] = x[X_VEL], x[X_VEL + 1], x[X_VEL + 2]
    else:
        va[0], va[1], va[2] = 0.0, 0.0, 0.0
    cmd = aux[A_THRUST_CMD:A_THRUST_CMD + 4]
    position_control(ctrl, veh, x, ref, va, cmd, dx, aux[A_POS_SCRATCH:A_POS_SCRATCH + 7])
    tau = aux[A_TAU_CMD:A_TAU_CMD + 3]
    attitude_control_trig(ctrl, veh, x, cmd, tau, dx, aux[A_SCRATCH + 3:A_SCRATCH + 15], sph, cph, sth, cth)
    rot = aux[A_ROTOR:A_ROTOR + ROTOR_OUT_SIZE]
    height = -x[X_POS + 2]
    tau_m = veh[V_MOTOR_TAU]
    if tau_m > 0.0:
        rotor_command(rkind, rp, rtab, cmd[0], tau[0], tau[1], tau[2], vrel, height, rot)
    else:
        rotor_solve(rkind, rp, rtab, cmd[0], tau[0], tau[1], tau[2], vrel, height, rot)
    wc = aux[A_ROTOR_CMD:A_ROTOR_CMD + N_MOTOR]
    for i in range(N_MOTOR):
        wc[i] = rot[i]
    arm = veh[V_ARM]
    if tau_m > 0.0:
        tz_inv = rot[8] - rot[9] + rot[10] - rot[11]  # the yaw torque the inverse delivers
        rotor_forward(rkind, rp, rtab, x[X_MOTOR:X_MOTOR + N_MOTOR], vrel, height, rot)
        ir = veh[V_IR]
        motor_yaw_allocation(x[X_MOTOR:X_MOTOR + N_MOTOR], wc, rot[8:12], tz_inv, ir, tau_m, rp[3], rp[4])
        slew = veh[V_MOTOR_SLEW]
        for i in range(N_MOTOR):
            dx[X_MOTOR + i] = motor_rate(x[X_MOTOR + i], wc[i], tau_m, slew)
        tz = reaction_torque(rot[8:12], dx[X_MOTOR:X_MOTOR + N_MOTOR], ir)
    else:
        for i in range(N_MOTOR):
            dx[X_MOTOR + i] = 0.0
        tz = rot[8] - rot[9] + rot[10] - rot[11]
    thrust = rot[4] + rot[5] + rot[6] + rot[7]
    tx = arm * (rot[7] - rot[5])
    ty = arm * (rot[4] - rot[6])
    aux[A_TAU] = tx
    aux[A_TAU + 1] = ty
    aux[A_TAU + 2] = tz
    aux[A_THRUST] = thrust
    omega_r = -rot[0] + rot[1] - rot[2] + rot[3]
    rigid_body_derivatives_trig(veh, x, R, thrust, tx, ty, tz, omega_r, vrel, dx, sph, cph, cth)


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def record(row, t, x, ref, aux):
    """Fill a record row (:data:`~quadrun.sim.columns.TS_COLUMNS`) for the state at time t."""
    row[C_T] = t
    for i in range(6):
        row[C_POS + i] = x[X_POS + i]
        row[C_REF + i] = ref[i]
    for i in range(6):
        row[C_ATT + i] = x[X_ATT + i]
    row[C_TAU] = aux[A_TAU]
    row[C_TAU + 1] = aux[A_TAU + 1]
    row[C_TAU + 2] = aux[A_TAU + 2]
    row[C_THRUST] = aux[A_THRUST]
    for i in range(4):
        row[C_RPM + i] = aux[A_ROTOR + i] * RAD_S_TO_RPM
    row[C_POWER] = aux[A_ROTOR + 12]
    row[C_WIND] = aux[A_WIND]
    row[C_WIND + 1] = aux[A_WIND + 1]
    row[C_WIND + 2] = aux[A_WIND + 2]
    row[C_MU] = aux[A_ROTOR + 13]
    row[C_MU + 1] = aux[A_ROTOR + 14]
    lr = aux[A_ROTOR + 15]
    row[C_MU + 2] = lr
    dxp = x[X_POS] - ref[0]
    dyp = x[X_POS + 1] - ref[1]
    dzp = x[X_POS + 2] - ref[2]
    row[C_DEV] = np.sqrt(dxp * dxp + dyp * dyp + dzp * dzp)
    row[C_CMD] = aux[A_ANGLE_CMD]
    row[C_CMD + 1] = aux[A_ANGLE_CMD + 1]
    row[C_CMD + 2] = aux[A_ANGLE_CMD + 2]
    row[C_VRS] = 1.0 if (lr > -2.0 and lr < 0.0) else 0.0
    row[C_SAT] = aux[A_ROTOR + 16]


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def check_state(x, dev, div):
    """Divergence status of a state (``div``: max tilt rad, ground margin m, max deviation m, max rate rad/s)."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return DIV_NAN
    if abs(x[X_ATT]) > div[0] or abs(x[X_ATT + 1]) > div[0]:
        return DIV_TILT
    if x[X_POS + 2] > div[1]:
        return DIV_GROUND
    if dev > div[2]:
        return DIV_DEVIATION
    if abs(x[X_RATE]) > div[3] or abs(x[X_RATE + 1]) > div[3] or abs(x[X_RATE + 2]) > div[3]:
        return DIV_RATE
    return OK


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def keep_row(out, every, k, row, metrics, corridor):
    """Fold step k's row into the metrics; copy it into ``out`` if step k is kept (k % every == 0)."""
    update_metrics(metrics, row, corridor)
    if k % every == 0:
        j = k // every
        if j < out.shape[0]:
            for c in range(row.shape[0]):
                out[j, c] = row[c]


@njit(cache=True)
def run_steps(k0, k1, n_steps, dt, x, ref, veh, ctrl, rkind, rp, rtab,
              wkind, wp, wfields, wcoef, wprof, wstate, noise, div, out, every, row, metrics, corridor):
    """Integrate steps k0..k1-1 in place on ``x``; record rows k0..k1 (k1 only at the end).

    Row k goes into ``metrics`` (:func:`quadrun.sim.metrics.update_metrics`)
    and, when k % every == 0, into ``out[k // every]`` (``out`` may have no
    rows: summary only). ``row`` is a scratch row (N_COLUMNS); ``corridor`` the run's corridor
    geometry (:func:`quadrun.paths.corridor.corridor_geometry`; no vertices: no corridor).

    Returns ``(status, k)``: status 0 and k = k1 when all steps were taken,
    otherwise the divergence code and the step at which the state was found
    diverged (rows 0..k are recorded).

    The scratch of the stages is allocated here, once per call; the steps
    run in :func:`integrate`, which borrows every array (no reference counting).
    """
    stages = np.empty((5, NX))  # k1..k4 and the stage state
    aux = np.zeros((2, N_AUX))  # the step's aux (recorded) and the other stages'
    R = np.empty((3, 3))
    return integrate(k0, k1, n_steps, dt, x, ref, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof,
                     wstate, noise, div, out, every, row, metrics, corridor, stages, aux, R)


@njit(cache=True, refcounts=False)  # hot: no reference counting (quadrun.jit)
def integrate(k0, k1, n_steps, dt, x, ref, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate,
              noise, div, out, every, row, metrics, corridor, stages, auxes, R):
    """:func:`run_steps` with its scratch given: ``stages`` (5, NX), ``auxes`` (2, N_AUX), ``R`` (3, 3)."""
    k1_ = stages[0]
    k2_ = stages[1]
    k3_ = stages[2]
    k4_ = stages[3]
    xs = stages[4]
    aux = auxes[0]
    auxs = auxes[1]
    h2 = 0.5 * dt
    for k in range(k0, k1):
        t = k * dt
        wind_step(wkind, wp, wfields, wcoef, wprof, wstate, noise[k], x[X_POS:X_POS + 3], x[X_VEL:X_VEL + 3],
                  x[X_ATT:X_ATT + 3], t, dt)
        r0 = ref[2 * k]
        rh = ref[2 * k + 1]
        r1 = ref[2 * k + 2]
        if k == 0 and veh[V_MOTOR_TAU] > 0.0:
            # the rotors start at the speeds the controller asks for at t = 0
            for i in range(N_MOTOR):
                x[X_MOTOR + i] = rp[3]
            derivatives(t, x, r0, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate, k1_, aux, R)
            for i in range(N_MOTOR):
                x[X_MOTOR + i] = aux[A_ROTOR_CMD + i]
        derivatives(t, x, r0, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate, k1_, aux, R)
        record(row, t, x, r0, aux)
        keep_row(out, every, k, row, metrics, corridor)
        status = check_state(x, row[C_DEV], div)
        if status != OK:
            return status, k
        for i in range(NX):
            xs[i] = x[i] + h2 * k1_[i]
        derivatives(t + h2, xs, rh, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate, k2_, auxs, R)
        for i in range(NX):
            xs[i] = x[i] + h2 * k2_[i]
        derivatives(t + h2, xs, rh, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate, k3_, auxs, R)
        for i in range(NX):
            xs[i] = x[i] + dt * k3_[i]
        derivatives(t + dt, xs, r1, veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate, k4_, auxs, R)
        for i in range(NX):
            x[i] += dt / 6.0 * (k1_[i] + 2.0 * k2_[i] + 2.0 * k3_[i] + k4_[i])
    if k1 == n_steps:
        t = n_steps * dt
        derivatives(t, x, ref[2 * n_steps], veh, ctrl, rkind, rp, rtab, wkind, wp, wfields, wcoef, wprof, wstate, k1_, aux, R)
        record(row, t, x, ref[2 * n_steps], aux)
        keep_row(out, every, n_steps, row, metrics, corridor)
        status = check_state(x, row[C_DEV], div)
        if status != OK:
            return status, n_steps
    return OK, k1
