"""Stub catenary and pantograph: the EN 50318 scenario's variables with no physics, so that a
co-simulation of them costs what the master and the FMI calls cost (``benchmarks/run.py``, section 5)."""
