"""The runtime of the pantocat FMUs: what every slave script builds on, carried inside every FMU.

``fmislave`` (the slave base class, :class:`~fmuruntime.fmislave.ModelSlave`: a model of the
``modelkit.model`` protocol behind a variable table), ``bundle`` (the isolated import of the
FMU's bundled code, the pythonfmu it runs on), ``fmustate`` (saved FMU states and their bytes)
and ``units`` (the units of variables from their names). The models themselves know nothing
of FMI: they build on ``modelkit``.
"""
