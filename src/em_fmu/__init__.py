"""The electromagnetic force on the pantograph head (issue 12): Biot–Savart field of the current
path (contact wire, head, arms) and the Lorentz force on the head, per ampere squared.

``biot_savart`` is the field and force kernel, ``current_paths`` the pantograph–catenary
current path from ``parameters.toml``, ``table`` the force table and ``model`` the
``modelkit.model`` protocol class. Plain numpy code (the table's evaluation compiled with numba);
``fmu/`` holds the Electromagnetics FMU's variable table.
"""
from pathlib import Path

from modelkit.numba_caches import key_caches_by_package

key_caches_by_package(Path(__file__).parent)  # before any kernel is imported (see modelkit.numba_caches)
