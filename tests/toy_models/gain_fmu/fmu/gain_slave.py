"""FMI 2.0 co-simulation slave ``Gain``: the variable table of ``gain_fmu.model.Gain`` (a toy of the tests)."""


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()


class Gain(_fmislave.ModelSlave):
    """A gain y = k·u + b with direct feedthrough."""

    description = "a gain y = k u + b with direct feedthrough (a toy of the tests)"
    version = PANTOCAT_VERSION
    default_experiment = _fmislave.pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.1)
    PARAMETER_FILE = "gain_fmu/parameters.toml"
    MODEL = "gain_fmu.model:Gain"
    VARIABLES = (
        _fmislave.Input("input_m", 0.0, "u, the value the gain multiplies"),
        _fmislave.Output("output_m", "k u + b, for the input of the same instant", (_fmislave.PARAMETERS,),
                         feedthrough=("input_m",)),
    )
