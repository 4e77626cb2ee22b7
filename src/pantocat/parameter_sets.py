"""The parameter sets pantocat runs (defaults, model-prefixed overrides), and the checks of a speed
and of results against what the models are valid for.

>>> params = parameters_with_overrides(["catenary.contact_wire.tension_N=18000"])
>>> params["catenary"]["contact_wire.tension_N"], params["pantograph"]["uplift.static_force_N"]
(18000.0, 120.0)
"""
from __future__ import annotations

import math

from catenary_fmu.parameters import default_parameters as catenary_defaults
from catenary_fmu.parameters import wave_speed_m_per_s
from modelkit.parameters import ParameterError, ParameterSet, parse_assignment
from pantograph_fmu.parameters import default_parameters as pantograph_defaults

MODELS = {"catenary": catenary_defaults, "pantograph": pantograph_defaults}

# Design practice keeps the running speed below this share of the contact-wire wave speed.
DESIGN_SHARE_OF_WAVE_SPEED = 0.7
# The catenary model is linear about its design lines (small-slope theory). The validated
# cases lift the contact wire by 50-100 mm; an uplift beyond this share of the system height
# (0.3 m of 1.2 m for the reference catenary) is far outside what the model is meant for.
VALID_UPLIFT_SHARE_OF_SYSTEM_HEIGHT = 0.25


def speed_notes(speed_kmh: float, tension_N: float, linear_mass_kg_per_m: float) -> list[str]:
    """Warnings for a speed near or beyond the wave speed of a contact wire (tension, mass per length).

    None for values without a wave speed: the model refuses those itself, naming them."""
    if not (tension_N > 0 and linear_mass_kg_per_m > 0 and math.isfinite(tension_N / linear_mass_kg_per_m)):
        return []
    wave_kmh = 3.6 * wave_speed_m_per_s(tension_N, linear_mass_kg_per_m)
    if speed_kmh >= wave_kmh:
        return [f"WARNING: {speed_kmh:g} km/h is AT OR ABOVE the contact-wire wave speed of {wave_kmh:.0f} km/h: "
                "the wire cannot carry the pantograph's disturbance ahead of it; expect non-physical results"]
    if speed_kmh > DESIGN_SHARE_OF_WAVE_SPEED * wave_kmh:
        return [f"note: {speed_kmh:g} km/h is above {DESIGN_SHARE_OF_WAVE_SPEED:.0%} of the contact-wire wave "
                f"speed of {wave_kmh:.0f} km/h (the usual design limit, {DESIGN_SHARE_OF_WAVE_SPEED * wave_kmh:.0f} km/h)"]
    return []


def validity_warnings(max_uplift_m: float, system_height_m: float) -> list[str]:
    """Warnings for results outside what the catenary model is valid for.

    >>> validity_warnings(0.08, 1.2)
    []
    >>> validity_warnings(2.5, 1.2)[0][:60]
    'WARNING: the contact wire is lifted by up to 2.5 m, more tha'
    """
    limit_m = VALID_UPLIFT_SHARE_OF_SYSTEM_HEIGHT * system_height_m
    if not max_uplift_m > limit_m:
        return []
    return [f"WARNING: the contact wire is lifted by up to {max_uplift_m:.3g} m, more than "
            f"{VALID_UPLIFT_SHARE_OF_SYSTEM_HEIGHT:.0%} of the system height ({limit_m:.3g} m): the "
            "catenary model (linear, small slopes) is not valid there; the results are not physical"]


def parameters_with_overrides(assignments) -> dict[str, ParameterSet]:
    """Default parameters of each model with the ``--set model.name=value`` overrides applied."""
    params = {model: load() for model, load in MODELS.items()}
    for text in assignments:
        try:
            name, value = parse_assignment(text)
        except ParameterError:
            raise ParameterError(f"--set {text!r}: expected NAME=VALUE, "
                                 "e.g. catenary.contact_wire.tension_N=18000") from None
        model, _, key = name.partition(".")
        if model not in params or not key:
            raise ParameterError(f"--set {text}: '{name}' must start with the model, "
                                 f"{' or '.join(m + '.' for m in MODELS)}")
        try:
            params[model].override(key, value)
        except ParameterError as err:
            raise ParameterError(f"--set {text}: {err}") from None
    return params
