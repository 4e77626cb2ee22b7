"""FMI 2.0 co-simulation slave ``StubPantograph``: the EN 50318 pantograph's variables on
``stub_fmu.model.StubPantograph`` (a toy of the benchmark)."""


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()
Input, Output = _fmislave.Input, _fmislave.Output


class StubPantograph(_fmislave.ModelSlave):
    """The Pantograph FMU's inputs and outputs over a prescribed head motion."""

    description = "the EN 50318 pantograph's interface over a prescribed head motion (a toy of the benchmark)"
    version = PANTOCAT_VERSION
    default_experiment = _fmislave.pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "stub_fmu/pantograph.toml"
    MODEL = "stub_fmu.model:StubPantograph"
    VARIABLES = (
        Input("contact_force_N", 0.0, "contact force on the head (checked, not used)"),
        *(Input(name, 0.0, "not used") for name in ("head_force_N", "frame_force_N", "base_height_m",
                                                     "base_velocity_m_per_s")),
        Output("head_height_m", "head height: a fixed sine in time", (_fmislave.PARAMETERS,)),
        Output("head_velocity_m_per_s", "its derivative"),
        Output("frame_height_m", "the head's mean height", (_fmislave.PARAMETERS,)),
        Output("frame_velocity_m_per_s", "0"),
        Output("pantograph_position_m", "speed times time", (_fmislave.PARAMETERS,)),
        Output("speed_m_per_s", "run.speed_kmh / 3.6", (_fmislave.PARAMETERS,)),
    )
