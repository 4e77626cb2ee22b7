"""Aerodynamic loads on the pantograph's parts: part model, calibration, force table (its evaluation compiled
with numba), co-simulation model."""
from pathlib import Path

from modelkit.numba_caches import key_caches_by_package

key_caches_by_package(Path(__file__).parent)  # before any kernel is imported (see modelkit.numba_caches)
