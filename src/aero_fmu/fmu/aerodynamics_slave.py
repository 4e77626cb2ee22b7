"""FMI 2.0 co-simulation slave ``Aerodynamics``: the variable table of ``aero_fmu.model.AerodynamicModel``
(the air loads on the pantograph's parts from a calibrated force table).

``pantocat.fmubuild`` (``make fmus``) copies this file into the FMU as
``resources/pantocat_aerodynamics_<bundle id>.py``, fills in ``BUNDLE_ID``, writes the bundle
loader in and the force table into the bundle (``aero_fmu/aerodynamics_table.csv``). Interface:
``README.md`` in this folder.

Keep module-level code free of file access: pythonfmu's native side executes this
file a second time on every instantiation, in the namespace of the first import.
"""


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()
_pythonfmu = _fmislave.pythonfmu
Input, Output, PARAMETERS = _fmislave.Input, _fmislave.Output, _fmislave.PARAMETERS

_INPUTS = (
    Input("speed_m_per_s", 160.0 / 3.6, "train speed (the PantographVehicle FMU's speed_m_per_s), forwards"),
    Input("head_wind_speed_m_per_s", 0.0, "speed of the wind against the direction of travel, added to the train "
                                          "speed (negative: a tail wind); 0 when not connected"),
    Input("working_height_m", 1.7, "contact-strip height above the base frame's mounting plane (the "
                                   "PantographVehicle FMU's working_height_m): sets the arms' angles"),
)
_INPUT_NAMES = tuple(variable.name for variable in _INPUTS)   # every load follows all three at once
_BODIES = {"head": "the head (strips, horns, suspension boxes, head support)",
           "upper_arm": "the upper arm (and the upper guide rod beside it)",
           "lower_arm": "the lower arm (and the lower guide rod beside it)"}


def _loads():
    for body, what in _BODIES.items():
        yield Output(f"{body}_force_x_N", f"air force on {what} at its centre of mass, along the pantograph's x axis "
                                          "(lower-arm pivot towards the knee)", (PARAMETERS, *_INPUT_NAMES),
                     feedthrough=_INPUT_NAMES)
        yield Output(f"{body}_force_z_N", f"air force on {what} at its centre of mass, upwards",
                     (PARAMETERS, *_INPUT_NAMES), feedthrough=_INPUT_NAMES)
        yield Output(f"{body}_moment_Nm", f"air pitching moment on {what} about its centre of mass (x towards z "
                                          "positive)", (PARAMETERS, *_INPUT_NAMES), feedthrough=_INPUT_NAMES)


class Aerodynamics(_fmislave.ModelSlave):
    """The air loads on the pantograph's head and arms from a force table calibrated on wind-tunnel uplift."""

    description = ("pantocat aerodynamics: the air loads (lift, drag, pitching moment) on the head, upper arm and "
                   "lower arm of the 160 km/h single-arm pantograph, from a force table over air speed and working "
                   "height for both directions of travel, calibrated so that the multibody pantograph's static "
                   "contact force matches the wind-tunnel values; outputs named as the PantographVehicle FMU's "
                   "external-load inputs")
    version = PANTOCAT_VERSION
    default_experiment = _pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "aero_fmu/parameters.toml"
    MODEL = "aero_fmu.model:AerodynamicModel"
    MODEL_FILES = {"table_file": "aero_fmu/aerodynamics_table.csv"}
    VARIABLES = (*_INPUTS, *_loads())
