"""The soil table: k_p ranges of the named soils ([V18] eq. 10, docs/PHYSICS.md S1).

Plain Python, no numpy and no numba, so that the scenario schema validates a soil preset
without loading the compiled physics; :mod:`refloat.physics.seabed` re-exports it.
"""

from __future__ import annotations

__all__ = ["SOILS", "soil_kp"]

#: Soil factor k_p ranges (low, high) [-]: breakout force F = (1 + k_p) G. The one soil table of
#: refloat (``seabed.soil`` presets resolve here).
#:
#: * coarse_sand, fine_sand, clay: [V18] eq. (10), after Sawicki & Mierczynski (2003).
#: * mud (very soft cohesive seafloor clay/silt): k_p 1.0-1.5, the range of the U.S. Naval Civil
#:   Engineering Laboratory breakout programme for objects partially embedded in soft cohesive
#:   sediments - Muga, B. J. (1968) "Ocean bottom breakout forces", NCEL Technical Report R-591;
#:   Lee, H. J. (1973) "Unaided breakout of partially embedded objects from cohesive seafloor
#:   soils", NCEL Technical Report R-755 (its force prediction holds to about +/-50 %, its
#:   breakout-time prediction to about +/-100 %); Liu, C. L. (1969) NCEL R-635 gives the
#:   time dependence F ~ T^-0.07 for cohesive soils (docs/PHYSICS.md S2: exponent n ~ 14). The
#:   reports give no single breakout time: it depends on the object, the embedment time and
#:   the lift; set ``seabed.breakout_time_s`` (t_ref of S2) for the case (docs/physical-mode.md).
SOILS = {"coarse_sand": (0.05, 0.10), "fine_sand": (0.15, 0.20), "clay": (0.25, 0.45), "mud": (1.0, 1.5)}

_WHICH = {"low": 0, "high": 1}


def soil_kp(name, which="mid"):
    """Soil factor k_p for a named soil ([V18] eq. 10).

    Parameters
    ----------
    name : str
        One of ``"coarse_sand"``, ``"fine_sand"``, ``"clay"``, ``"mud"`` [-].
    which : str
        ``"low"``, ``"mid"`` (midpoint of the range) or ``"high"`` [-].

    Returns
    -------
    float
        Soil factor k_p [-].

    Raises
    ------
    ValueError
        For an unknown soil name or range selector.
    """
    if name not in SOILS:
        raise ValueError(f"unknown soil {name!r}; choose one of {', '.join(SOILS)}")
    low, high = SOILS[name]
    if which == "mid":
        return 0.5 * (low + high)
    if which not in _WHICH:
        raise ValueError(f"unknown range selector {which!r}; choose one of low, mid, high")
    return (low, high)[_WHICH[which]]
