"""Newton-Euler rigid-body dynamics of the quad-copter (paper Sec. IV.A, Eqs. 8, 13).

State (first 12 entries of the loop's state vector)::

    0:3  r      position, inertial (x east, y south, z down), m
    3:6  v      velocity, inertial, m/s
    6:9  Theta  Euler angles (phi, theta, psi), 3-2-1 sequence, rad
    9:12 Omega  body rates (p, q, r), rad/s

Forces: thrust T along -z_body, gravity m g along +z, the lumped drag of
Bangura et al. (2017) as used by the paper (Eq. 8)::

    D_B = -c_bar T diag(1, 1, 0) V_rel_B,    V_rel_B = R (v - v_wind)

Moments: rotor torques plus the rotor gyroscopic moment
-Omega x (0, 0, I_r Omega_r), Omega_r = -w1 + w2 - w3 + w4 (rotors 1 and 3
spin counter-clockwise seen from above, i.e. about -z_body)::

    I dOmega/dt = tau - Omega x (I Omega) - Omega x h_r
"""

from __future__ import annotations

import numpy as np
from quadrun.jit import njit

N_STATE = 12


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def body_from_inertial(phi, theta, psi, R):
    """DCM R (3x3) mapping inertial components to body components (3-2-1)."""
    dcm_from_trig(np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi), R)


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def dcm_from_trig(sph, cph, sth, cth, sps, cps, R):
    """:func:`body_from_inertial` from the sines and cosines of roll, pitch and yaw."""
    R[0, 0] = cth * cps
    R[0, 1] = cth * sps
    R[0, 2] = -sth
    R[1, 0] = sph * sth * cps - cph * sps
    R[1, 1] = sph * sth * sps + cph * cps
    R[1, 2] = sph * cth
    R[2, 0] = cph * sth * cps + sph * sps
    R[2, 1] = cph * sth * sps - sph * cps
    R[2, 2] = cph * cth


@njit(cache=True)
def euler_rates(phi, theta, p, q, r, out):
    """Theta_dot = W(Theta) Omega for 3-2-1 Euler angles."""
    sph, cph = np.sin(phi), np.cos(phi)
    tth = np.tan(theta)
    cth = np.cos(theta)
    out[0] = p + (q * sph + r * cph) * tth
    out[1] = q * cph - r * sph
    out[2] = (q * sph + r * cph) / cth


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def rigid_body_derivatives(veh, x, R, thrust, tau_x, tau_y, tau_z, omega_r, vrel_b, dx):
    """Derivatives of the 12 rigid-body states (:func:`rigid_body_derivatives_trig`)."""
    rigid_body_derivatives_trig(veh, x, R, thrust, tau_x, tau_y, tau_z, omega_r, vrel_b, dx, np.sin(x[6]),
                                np.cos(x[6]), np.cos(x[7]))


@njit(cache=True, inline="always", refcounts=False)  # hot: inlined, no reference counting (quadrun.jit)
def rigid_body_derivatives_trig(veh, x, R, thrust, tau_x, tau_y, tau_z, omega_r, vrel_b, dx, sph, cph, cth):
    """Derivatives of the 12 rigid-body states, given sin, cos of the roll x[6] and cos of the pitch x[7].

    Parameters
    ----------
    veh : vehicle parameters (:mod:`quadrun.vehicle.params`).
    x : state; R : DCM of x's attitude (inertial -> body).
    thrust : total rotor thrust, N; tau_* : body torques from the rotors, N m.
    omega_r : net rotor speed -w1 + w2 - w3 + w4, rad/s (gyroscopic moment).
    vrel_b : air-relative velocity in the body frame, m/s.
    dx : output, first 12 entries written.
    """
    m = veh[0]
    g = veh[1]
    ix, iy, iz, ir, cbar = veh[3], veh[4], veh[5], veh[6], veh[7]
    # body-frame force: drag in the rotor plane, thrust along -z_body
    fbx = -cbar * thrust * vrel_b[0]
    fby = -cbar * thrust * vrel_b[1]
    fbz = -thrust
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    # R^T f_B / m + g e3
    dx[3] = (R[0, 0] * fbx + R[1, 0] * fby + R[2, 0] * fbz) / m
    dx[4] = (R[0, 1] * fbx + R[1, 1] * fby + R[2, 1] * fbz) / m
    dx[5] = (R[0, 2] * fbx + R[1, 2] * fby + R[2, 2] * fbz) / m + g
    p, q, r = x[9], x[10], x[11]
    tth = np.tan(x[7])
    dx[6] = p + (q * sph + r * cph) * tth
    dx[7] = q * cph - r * sph
    dx[8] = (q * sph + r * cph) / cth
    hr = ir * omega_r
    # Omega x (I Omega) and Omega x (0, 0, hr)
    dx[9] = (tau_x - (q * iz * r - r * iy * q) - q * hr) / ix
    dx[10] = (tau_y - (r * ix * p - p * iz * r) + p * hr) / iy
    dx[11] = (tau_z - (p * iy * q - q * ix * p)) / iz
