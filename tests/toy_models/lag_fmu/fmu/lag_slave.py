"""FMI 2.0 co-simulation slave ``Lag``: the variable table of ``lag_fmu.model.Lag`` (a toy of the tests)."""


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()


class Lag(_fmislave.ModelSlave):
    """First-order lag x' = (u - x)/tau."""

    description = "a first-order lag, the smallest pantocat FMU (a toy of the tests)"
    version = PANTOCAT_VERSION
    default_experiment = _fmislave.pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.1)
    PARAMETER_FILE = "lag_fmu/parameters.toml"
    MODEL = "lag_fmu.model:Lag"
    VARIABLES = (
        _fmislave.Input("target_m", 0.0, "the value the lag follows, at the END of the step"),
        _fmislave.Output("value_m", "the lagging value", ("initial.value_m",)),
    )
