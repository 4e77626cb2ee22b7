"""Planar multibody dynamics: systems as data (model), index-3 generalized-α stepping with joint friction
(integrator), and the single-arm pantograph built on them (pantograph)."""
