"""Linear design model of [V18] eq. (19)-(27), in [V18]'s own frame.

z up (height above the seabed), w positive up, and pitch positive bow-down: the frame in which
eq. (19) is consistent as printed (see ``docs/paper-mode.md``). Built from the same
:class:`~refloat.models.paper.params.PaperParams` as the nonlinear plant.
"""

from __future__ import annotations

import numpy as np

from refloat.models.paper.params import gas_density_at

__all__ = ["linear_model"]


def linear_model(p, design_depth=None):
    """Linear design model of [V18] eq. (19)-(27) in [V18]'s frame (docs/PHYSICS.md C1).

    States ``x_s = [q, theta, w, z]`` (pitch rate and pitch bow-down positive, heave
    velocity up, height above the seabed), input ``u_c = V`` (gas volume in excess of
    neutral, B3).

    Parameters
    ----------
    p : PaperParams
        Plant parameters.
    design_depth : float, optional
        Depth at which rho_g of eq. (23) is taken [m]; default the seabed.

    Returns
    -------
    A : numpy.ndarray
        System matrix M0^-1 A0, shape (4, 4).
    B : numpy.ndarray
        Input matrix M0^-1 B0, shape (4, 1).
    M0, A0, B0 : numpy.ndarray
        The matrices of eq. (21)-(23).
    """
    d = p.derivatives
    depth = p.water_depth if design_depth is None else design_depth
    rho_g = float(gas_density_at(depth, p))
    m, xg = p.mass, p.x_g
    # z_B B - z_G W in [V18]'s up-positive z: hull CB, bags carrying the wet weight at
    # neutral, and the weight at the CG; NED z values change sign.
    g_wet = p.wet_weight
    hull_b = p.rho * p.gravity * p.displacement
    stiffness_arm = -(p.z_b * hull_b + p.lift_z * g_wet) + p.z_g * p.weight
    m0 = np.array([
        [-m * xg - d.z_qdot, 0.0, m - d.z_wdot, 0.0],
        [p.inertia - d.m_qdot, 0.0, -m * xg - d.m_wdot, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 0.0],
    ])
    a0 = np.array([
        [d.z_q, 0.0, d.z_w, 0.0],
        [d.m_q, -(1.0 + p.k_p) * stiffness_arm, d.m_w, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    ])
    b0 = np.array([[(p.rho - rho_g) * p.gravity], [-(p.rho - rho_g) * p.gravity * p.lift_x], [0.0], [0.0]])
    m0_inv = np.linalg.inv(m0)
    return m0_inv @ a0, m0_inv @ b0, m0, a0, b0

