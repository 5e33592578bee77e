"""Environment: ocean current (constant + Gauss-Markov, depth profile) and relative velocity.

Pure functions of numbers or numpy arrays (those the plant calls compiled into the engine as they are) (docs/PHYSICS.md E1 and the nu_r of R1). Random numbers are never
drawn here: the caller passes pre-drawn standard normals (e.g. from
``numpy.random.default_rng(seed).standard_normal(shape)``), so seeding and batch
layout stay in the caller's hands. Every argument broadcasts over leading batch
dimensions; nothing is mutated in place.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable

__all__ = [
    "gauss_markov_step",
    "current_step",
    "current_profile",
    "current_components",
    "relative_velocity",
]


@jitable
def gauss_markov_step(x, dt, normals, mu, sigma, mean=0.0):
    """One exact step of a first-order Gauss-Markov (Ornstein-Uhlenbeck) process (E1).

    x_{k+1} = mean + (x_k - mean) e^{-mu dt} + sigma sqrt(1 - e^{-2 mu dt}) n_k,

    the exact discretisation of dx/dt = -mu (x - mean) + white noise, whose stationary
    standard deviation is ``sigma`` for any step size.

    Parameters
    ----------
    x : array-like
        Current value [any unit u].
    dt : array-like
        Time step, >= 0 [s].
    normals : array-like
        Pre-drawn standard normal numbers, one per element of the output [-].
    mu : array-like
        Inverse correlation time, >= 0 [1/s] (0 freezes the process).
    sigma : array-like
        Stationary standard deviation [u].
    mean : array-like
        Mean value [u].

    Returns
    -------
    numpy.ndarray
        Value after the step [u].
    """
    decay_arg = -mu * dt
    decay = np.exp(decay_arg)
    # 1 - e^{-2 mu dt} via expm1 keeps small steps accurate
    spread = sigma * np.sqrt(-np.expm1(2.0 * decay_arg))
    return mean + (x - mean) * decay + spread * normals


def current_step(
    state,
    dt,
    rng_normals,
    mu,
    sigma,
    mean,
    speed_min=0.0,
    speed_max=np.inf,
):
    """Advance the current speed and direction by one Gauss-Markov step (E1).

    ``state[..., 0]`` is the current speed V_c and ``state[..., 1]`` its direction;
    ``mu``, ``sigma`` and ``mean`` broadcast against ``state`` (pass length-2 arrays
    for different speed and direction parameters). A constant current is
    ``sigma = 0`` with the state at ``mean``.

    Parameters
    ----------
    state : array-like
        Shape ``(..., 2)``: speed [m/s] and direction [rad].
    dt : array-like
        Time step [s]; broadcasts against ``state[..., 0]`` if given per run as ``(..., 1)``.
    rng_normals : array-like
        Pre-drawn standard normals, same shape as ``state`` [-].
    mu : array-like
        Inverse correlation times [1/s], e.g. ``[mu_speed, mu_direction]``.
    sigma : array-like
        Stationary standard deviations, e.g. ``[sigma_speed [m/s], sigma_direction [rad]]``.
    mean : array-like
        Mean speed [m/s] and direction [rad].
    speed_min : float
        Lower speed saturation [m/s] (Fossen-style saturation; 0 keeps it non-negative).
    speed_max : float
        Upper speed saturation [m/s].

    Returns
    -------
    numpy.ndarray
        New state, same shape as ``state``: speed [m/s], direction [rad].

    Notes
    -----
    ASSUMED: exact (not Euler) discretisation and saturation of the speed only; the
    direction is not wrapped (continuous angle).
    """
    new = gauss_markov_step(np.asarray(state, dtype=float), dt, rng_normals, np.asarray(mu, dtype=float),
                            np.asarray(sigma, dtype=float), np.asarray(mean, dtype=float))
    speed = np.clip(new[..., :1], speed_min, speed_max)
    return np.concatenate([speed, new[..., 1:]], axis=-1)


def current_profile(depth, table_depth, table_value):
    """Depth profile of the current by linear interpolation of a table (E1 option).

    Outside the table the end values are held constant.

    Parameters
    ----------
    depth : array-like
        Depth(s) where the profile is wanted, any shape [m].
    table_depth : array-like
        Strictly increasing depths of the table, 1-D [m].
    table_value : array-like
        Current speed at those depths [m/s], or a dimensionless shape factor [-] that
        multiplies the Gauss-Markov speed.

    Returns
    -------
    numpy.ndarray
        Interpolated value, shape of ``depth`` [m/s] or [-].

    Raises
    ------
    ValueError
        If the table depths are not strictly increasing or the lengths differ.
    """
    table_depth = np.asarray(table_depth, dtype=float)
    table_value = np.asarray(table_value, dtype=float)
    if table_depth.ndim != 1 or table_depth.shape != table_value.shape:
        raise ValueError("table_depth and table_value must be 1-D arrays of the same length")
    if np.any(np.diff(table_depth) <= 0.0):
        raise ValueError("table_depth must be strictly increasing")
    return np.interp(np.asarray(depth, dtype=float), table_depth, table_value)


@jitable
def current_components(speed, direction, heading=0.0, elevation=0.0):
    """Earth-frame current components in the vessel's vertical plane (E1).

    U_c = V_c cos(alpha) cos(beta - psi) along x_n (the plane of motion),
    W_c = V_c sin(alpha), positive down.

    Parameters
    ----------
    speed : array-like
        Current speed V_c [m/s].
    direction : array-like
        Horizontal direction the current flows towards, beta [rad].
    heading : array-like
        Heading of the vessel's x_n axis, psi [rad].
    elevation : array-like
        Vertical angle of the current, positive downward flow, alpha [rad].

    Returns
    -------
    u_current : numpy.ndarray
        Horizontal component U_c along x_n [m/s].
    w_current : numpy.ndarray
        Vertical component W_c, positive down [m/s].

    Notes
    -----
    ASSUMED: 3-DOF longitudinal model, the cross-plane component V_c sin(beta - psi)
    is discarded.
    """
    u_current = speed * np.cos(elevation) * np.cos(direction - heading)
    return u_current, speed * np.sin(elevation)


@jitable
def relative_velocity(u, w, theta, u_current, w_current):
    """Body-frame velocity relative to the water, nu_r = nu - nu_c (R1).

    nu_c = [U_c cos(theta) - W_c sin(theta), U_c sin(theta) + W_c cos(theta)], the
    inverse of the R2 kinematics.

    Parameters
    ----------
    u : array-like
        Body surge velocity [m/s].
    w : array-like
        Body heave velocity (body z, down) [m/s].
    theta : array-like
        Pitch angle, bow-up positive [rad].
    u_current : array-like
        Earth-frame horizontal current U_c along x_n [m/s].
    w_current : array-like
        Earth-frame vertical current W_c, positive down [m/s].

    Returns
    -------
    u_r : numpy.ndarray
        Relative surge velocity [m/s].
    w_r : numpy.ndarray
        Relative heave velocity [m/s].
    """
    c = np.cos(theta)
    s = np.sin(theta)
    return u - (u_current * c - w_current * s), w - (u_current * s + w_current * c)
