"""Shared framework of the pantocat models: parameter files, time integrators, the FMU runtime.

Every model package (``catenary_fmu``, ``pantograph_fmu``) keeps its physics in plain
numpy code on top of ``parameters`` (parameter files), ``integrators`` (generalized-α
schemes) and ``errors`` (the base of the errors whose message is the whole story), so
that the physics runs and is tested without FMI. The FMU runtime that the slave scripts
build on travels in every FMU with the model: ``fmislave`` (the slave base class),
``bundle`` (the isolated import of the bundled code, the pythonfmu it runs on),
``fmustate`` (saved FMU states and their bytes) and ``units`` (units from names).
"""
