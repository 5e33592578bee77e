"""Sensors: pressure-derived depth with noise and quantisation, sample-and-hold, ascent rate.

Pure functions of numbers or numpy arrays (those the plant calls compiled into the engine as they are) (docs/PHYSICS.md E3, with the differencing of V8). Random numbers
are never drawn here: the caller passes pre-drawn standard normals, so seeding and
batch layout stay in the caller's hands. Every argument broadcasts over leading
batch dimensions; nothing is mutated in place.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import where
from refloat.constants import GRAVITY, P_ATM, RHO_SEA
from refloat.physics.gas import ambient_pressure

__all__ = [
    "quantize",
    "pressure_sensor",
    "depth_from_pressure",
    "pressure_depth",
    "sample_and_hold",
    "low_pass_step",
    "differenced_ascent_rate",
    "ascent_rate_estimate",
]


@jitable
def quantize(value, resolution):
    """Round to the nearest multiple of a resolution (ties rounded up), E3.

    Parameters
    ----------
    value : array-like
        Value to quantise [any unit u].
    resolution : array-like
        Quantisation step [u]; 0 (or negative) leaves the value unchanged.

    Returns
    -------
    numpy.ndarray
        Quantised value [u].
    """
    positive = resolution > 0.0
    res_safe = where(positive, resolution, 1.0)
    return where(positive, res_safe * np.floor(value / res_safe + 0.5), value)


@jitable
def pressure_sensor(
    depth,
    normals,
    noise_std=0.0,
    resolution=0.0,
    bias=0.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Pressure transducer reading: hydrostatic pressure + bias + Gaussian noise, quantised (E3).

    Parameters
    ----------
    depth : array-like
        True depth of the sensor [m].
    normals : array-like
        Pre-drawn standard normals, one per reading [-].
    noise_std : array-like
        Noise standard deviation sigma_p [Pa].
    resolution : array-like
        Output resolution of the transducer [Pa]; 0 for none.
    bias : array-like
        Constant offset [Pa].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    numpy.ndarray
        Measured absolute pressure [Pa].

    Notes
    -----
    ASSUMED: white Gaussian noise, constant bias, no drift or lag of the transducer.
    """
    p = ambient_pressure(depth, rho_water=rho_water, gravity=gravity, p_atm=p_atm)
    p = p + bias + noise_std * normals
    return quantize(p, resolution)


@jitable
def depth_from_pressure(pressure, rho_water=RHO_SEA, gravity=GRAVITY, p_atm=P_ATM):
    """Depth from an absolute pressure, d = (p - p_atm)/(rho g) (inverse of G1), E3.

    Parameters
    ----------
    pressure : array-like
        Absolute pressure [Pa].
    rho_water : float
        Sea-water density assumed by the depth computation [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    numpy.ndarray
        Depth, positive down [m].
    """
    return (pressure - p_atm) / (rho_water * gravity)


@jitable
def pressure_depth(
    depth,
    normals,
    noise_std=0.0,
    resolution=0.0,
    bias=0.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Pressure-derived depth measurement: :func:`pressure_sensor` then :func:`depth_from_pressure` (E3).

    Parameters
    ----------
    depth : array-like
        True depth [m].
    normals : array-like
        Pre-drawn standard normals [-].
    noise_std : array-like
        Pressure noise standard deviation [Pa] (depth noise is noise_std/(rho g) [m]).
    resolution : array-like
        Pressure resolution [Pa].
    bias : array-like
        Pressure offset [Pa].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    numpy.ndarray
        Measured depth [m].
    """
    p = pressure_sensor(depth, normals, noise_std, resolution, bias, rho_water, gravity, p_atm)
    return depth_from_pressure(p, rho_water, gravity, p_atm)


def sample_and_hold(time, last_sample_time, held_value, new_value, interval, tolerance=1e-9):
    """Zero-order hold of a sampled signal on a fixed sampling grid (E3).

    A new sample is taken when ``time - last_sample_time >= interval`` (within a
    relative ``tolerance`` of the interval, against round-off in accumulated time).
    The returned sample time stays on the grid last_sample_time + k interval, so a
    caller stepping with a dt that does not divide the interval does not drift. A
    ``last_sample_time`` of ``-inf`` takes the first sample at ``time``.

    Parameters
    ----------
    time : array-like
        Current time [s].
    last_sample_time : array-like
        Time of the sample currently held [s]; ``-numpy.inf`` before the first sample.
    held_value : array-like
        Value currently held [any unit u].
    new_value : array-like
        Fresh measurement available now [u].
    interval : array-like
        Sampling interval Delta t_s, > 0 [s].
    tolerance : float
        Relative tolerance on the interval [-].

    Returns
    -------
    value : numpy.ndarray
        Held value after this call [u].
    sample_time : numpy.ndarray
        Time stamp of the held value [s].
    due : numpy.ndarray of bool
        True where a new sample was taken [-].
    """
    t = np.asarray(time, dtype=float)
    last = np.asarray(last_sample_time, dtype=float)
    interval = np.asarray(interval, dtype=float)
    first = ~np.isfinite(last)
    last_safe = where(first, t, last)
    steps = np.floor((t - last_safe) / interval + tolerance)
    due = first | (steps >= 1.0)
    sample_time = where(first, t, where(due, last_safe + steps * interval, last))
    value = where(due, np.asarray(new_value, dtype=float), np.asarray(held_value, dtype=float))
    return value, sample_time, due


@jitable
def low_pass_step(previous, value, dt, tau):
    """One exact step of a first-order low-pass filter, y + (1 - e^{-dt/tau})(x - y) (E3, V8).

    Parameters
    ----------
    previous : array-like
        Filter output at the previous step y_{k-1} [any unit u].
    value : array-like
        New input x_k [u].
    dt : array-like
        Step between filter updates (the sampling interval) [s].
    tau : array-like
        Filter time constant [s]; 0 passes the input through.

    Returns
    -------
    numpy.ndarray
        Filter output y_k [u].
    """
    positive = tau > 0.0
    gain = where(positive, -np.expm1(-dt / where(positive, tau, 1.0)), 1.0)
    return previous + gain * (value - previous)


@jitable
def differenced_ascent_rate(depth_previous, depth_now, interval):
    """Ascent rate by differencing two consecutive depth samples, (d_{k-1} - d_k)/Delta t_s (E3, V8).

    Parameters
    ----------
    depth_previous : array-like
        Depth sample d_{k-1} [m].
    depth_now : array-like
        Depth sample d_k [m].
    interval : array-like
        Sampling interval, > 0 [s].

    Returns
    -------
    numpy.ndarray
        Ascent rate, positive up [m/s].
    """
    return (depth_previous - depth_now) / interval


@jitable
def ascent_rate_estimate(depth_previous, depth_now, interval, rate_previous, tau=0.0):
    """Low-pass filtered differenced ascent rate, the velocity fed to the Farrell PID (E3, V8).

    Call once per sample: it returns the new filter state.

    Parameters
    ----------
    depth_previous : array-like
        Depth sample d_{k-1} [m].
    depth_now : array-like
        Depth sample d_k [m].
    interval : array-like
        Sampling interval, > 0 [s].
    rate_previous : array-like
        Previous filtered estimate [m/s].
    tau : array-like
        Filter time constant [s]; 0 for the raw difference.

    Returns
    -------
    numpy.ndarray
        Filtered ascent-rate estimate, positive up [m/s].
    """
    raw = differenced_ascent_rate(depth_previous, depth_now, interval)
    return low_pass_step(rate_previous, raw, interval, tau)
