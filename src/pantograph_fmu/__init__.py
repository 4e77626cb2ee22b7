"""The pantographs: the EN 50318 lumped two-mass model, and the multibody pantograph on its rail vehicle.

EN 50318: ``lumped`` (the physics as plain numpy code) and ``model``, the FMI slave
``fmu/pantograph_slave.py``. Pantograph–vehicle: ``multibody/`` (the mechanism's formulation,
integrator and kernels), ``vehicle``, ``track``, ``head_roll``, ``step_kernel`` (the whole step
compiled) and ``vehicle_model``, the FMI slave ``fmu/pantograph_vehicle_slave.py``.
"""
from pathlib import Path

from modelkit.numba_caches import key_caches_by_package

key_caches_by_package(Path(__file__).parent)  # before any kernel is imported (see modelkit.numba_caches)

