"""The framework every pantocat model is built from: parameter files, time integrators, the model protocol.

Every model package (``catenary_fmu``, ``pantograph_fmu``) keeps its physics in plain
numpy code on top of ``parameters`` (parameter files), ``integrators`` (generalized-α
schemes), ``model`` (the protocol a co-simulation component follows) and ``errors`` (the
base of the errors whose message is the whole story), so that the physics runs and is
tested without FMI. The FMU runtime that turns such a model into an FMU is ``fmuruntime``.
"""
