"""Units from variable names: the parameter files' convention is that the unit is the suffix.

>>> unit_of("contact_wire.tension_N"), unit_of("uplift_support_m[3]"), strip_unit("tension_N")
('N', 'm', 'tension')
>>> unit_of("track.psd_cutoff_rad_per_m"), unit_of("track.psd_A_m_rad"), unit_of("head_moment_Nm")
('rad/m', 'm.rad', 'N.m')
>>> unit_of("train_current_A"), unit_of("head.strip_resistance_ohm_per_m"), unit_of("head.support_resistance_ohm")
('A', 'Ohm/m', 'Ohm')
"""
from __future__ import annotations

# Unit from the suffix of a name (the parameter files' convention); longest suffix first.
_UNIT_SUFFIXES = (
    ("_ohm_per_m", "Ohm/m"), ("_kg_per_m", "kg/m"), ("_Ns_per_m", "N.s/m"), ("_N_per_m", "N/m"), ("_m_per_s", "m/s"),
    ("_rad_per_m", "rad/m"), ("_per_s", "1/s"), ("_Nm2", "N.m2"), ("_kgm2", "kg.m2"), ("_kmh", "km/h"),
    ("_m_rad", "m.rad"), ("_rad", "rad"), ("_deg", "deg"), ("_kg", "kg"), ("_Nm", "N.m"),
    ("_ohm", "Ohm"), ("_N", "N"), ("_m", "m"), ("_s", "s"), ("_A", "A"),
)
# FMI 2.0 UnitDefinitions: SI base-unit exponents (and factor) of every unit used.
UNIT_DEFINITIONS = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "km/h": {"m": 1, "s": -1, "factor": 1 / 3.6},
    "kg": {"kg": 1},
    "kg/m": {"kg": 1, "m": -1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m2": {"kg": 1, "m": 3, "s": -2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "rad": {"rad": 1},
    "deg": {"rad": 1, "factor": 3.141592653589793 / 180},
    "rad/m": {"rad": 1, "m": -1},
    "m.rad": {"m": 1, "rad": 1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg.m2": {"kg": 1, "m": 2},
    "A": {"A": 1},
    "Ohm": {"kg": 1, "m": 2, "s": -3, "A": -2},
    "Ohm/m": {"kg": 1, "m": 1, "s": -3, "A": -2},
}


def strip_unit(name: str) -> str:
    """``name`` without its unit suffix (``tension_N`` → ``tension``)."""
    for suffix, _ in _UNIT_SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def unit_of(name: str) -> str | None:
    """The unit a variable name announces by its suffix (``contact_wire.tension_N`` → ``N``)."""
    base = name.split("[", 1)[0]
    for suffix, unit in _UNIT_SUFFIXES:
        if base.endswith(suffix):
            return unit
    return None
