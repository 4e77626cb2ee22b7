"""Aerodynamic loads on the pantograph's parts: part model, calibration, force table, co-simulation model."""
