"""FMI 2.0 co-simulation slave ``StubCatenary``: the EN 50318 catenary's variables on
``stub_fmu.model.StubCatenary`` (a toy of the benchmark)."""


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()
Input, Output, STATIC = _fmislave.Input, _fmislave.Output, ("head_height_m", _fmislave.PARAMETERS)
SUPPORTS = 21  # as many support outputs as the Catenary FMU declares


class StubCatenary(_fmislave.ModelSlave):
    """The Catenary FMU's inputs and outputs over a linear spring."""

    description = "the EN 50318 catenary's interface over a linear spring (a toy of the benchmark)"
    version = PANTOCAT_VERSION
    default_experiment = _fmislave.pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "stub_fmu/catenary.toml"
    MODEL = "stub_fmu.model:StubCatenary"
    VARIABLES = (
        Input("pantograph_position_m", 0.0, "position of the pantograph (checked, not used)"),
        Input("head_height_m", 0.045, "head height"),
        Input("head_velocity_m_per_s", 0.0, "not used"),
        Output("contact_force_N", "stiffness times head height", STATIC),
        Output("wire_height_m", "the head height", STATIC),
        Output("uplift_m", "the head height", STATIC),
        Output("lateral_position_m", "0", STATIC),
        Output("active_set_iterations", "0", kind="Integer"),
        Output("uplift_support_m", lambda k: f"0 at support {k}", STATIC, size=SUPPORTS),
        _fmislave.CalculatedParameter("support_count", lambda values: int(values["geometry.n_spans"]) + 1,
                                      "number of supports", ("geometry.n_spans",)),
    )
