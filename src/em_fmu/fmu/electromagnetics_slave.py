"""FMI 2.0 co-simulation slave ``Electromagnetics``: the variable table of ``em_fmu.model.ElectromagneticModel``
(the electromagnetic load on the pantograph from its force table, times the train current squared).

``pantocat.fmubuild`` (``make fmus``) copies this file into the FMU as
``resources/pantocat_electromagnetics_<bundle id>.py``, fills in ``BUNDLE_ID`` and writes the bundle
loader in; the model packages and the force table (``em_fmu/force_table.csv``, built by
``em_fmu.table.write_default_table``, as ``pantocat em table`` does) travel in
``resources/python-bundle``. Interface and behaviour: ``README.md`` in this folder.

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
    Input("working_height_m",
          lambda d: 0.5 * (d["table.lowest_working_height_m"] + d["table.highest_working_height_m"]),
          "contact-strip height above the base frame's mounting plane (the pantograph-vehicle FMU's "
          "working_height_m); outside the table's range the nearest edge value is used, with a warning once"),
    Input("lateral_position_m", 0.0,
          "lateral position of the contact point on the head, +y to the left of the direction of travel "
          "(the catenary's lateral_position_m); clamped to the table like the height"),
    Input("train_current_A", lambda d: d["current.rated_current_A"],
          "the train current; used with current.use_current_input true, else current.rated_current_A "
          "(the load goes with its square, so its sign does not matter)"),
)
# every output follows all of this step's inputs at once (a force table has no memory)
_INPUT_NAMES = tuple(variable.name for variable in _INPUTS)


class Electromagnetics(_fmislave.ModelSlave):
    """The electromagnetic force on the pantograph's head and frame: Biot-Savart force table times I²."""

    description = ("pantocat electromagnetics: the Lorentz force of the train current on the pantograph (head "
                   "strips, shunts, head support, arms) in the field of the contact wire and of the pantograph's "
                   "own current path, from a Biot-Savart force table per ampere squared over working height and "
                   "lateral contact position, times the train current squared (direct feedthrough)")
    version = PANTOCAT_VERSION
    default_experiment = _pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "em_fmu/parameters.toml"
    MODEL = "em_fmu.model:ElectromagneticModel"
    MODEL_FILES = {"table_file": "em_fmu/force_table.csv"}
    VARIABLES = (
        *_INPUTS,
        Output("head_force_N", "vertical electromagnetic force on the head (its strips and carriers), up positive",
               (PARAMETERS,), feedthrough=_INPUT_NAMES),
        Output("head_rolling_moment_Nm", "electromagnetic rolling moment on the head about the longitudinal "
                                         "axis, lifting its +y (left) side positive", (PARAMETERS,),
               feedthrough=_INPUT_NAMES),
        Output("frame_force_N", "electromagnetic load on the frame (shunts, head support, arms) as the vertical "
                                "force at the head support doing the same virtual work, up positive",
               (PARAMETERS,), feedthrough=_INPUT_NAMES),
    )
