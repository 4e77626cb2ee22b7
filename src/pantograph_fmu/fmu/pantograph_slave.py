"""FMI 2.0 co-simulation slave ``Pantograph``: the variable table of ``pantograph_fmu.model.PantographModel``.

``pantocat.fmubuild`` (``make fmus``) copies this file into the FMU as
``resources/pantocat_pantograph_<bundle id>.py``, fills in ``BUNDLE_ID`` and writes
the bundle loader in; the model packages travel in ``resources/python-bundle`` and are
imported in isolation (``fmuruntime.bundle``). Interface and behaviour: ``src/pantograph_fmu/fmu/README.md``.

Keep module-level code free of file access: pythonfmu's native side executes this
file a second time on every instantiation, in the namespace of the first import.
"""


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()
_pythonfmu = _fmislave.pythonfmu
Input, Output = _fmislave.Input, _fmislave.Output

# Inputs for the multibody pantograph and rail vehicle to come (and force tables): external vertical
# forces on head and frame, and the base the frame stands on moving with the vehicle roof.
_EXTERNAL = {
    "head_force_N": "external vertical force on the head (aerodynamic uplift, say) at the END of the step, upwards "
                    "positive",
    "frame_force_N": "external vertical force on the frame at the END of the step, upwards positive",
    "base_height_m": "vertical displacement of the base (vehicle roof) at the END of the step, upwards from its rest "
                     "position; the frame spring and damper stand on it",
    "base_velocity_m_per_s": "vertical velocity of the base at the END of the step, upwards",
}

STATIC = ("contact_force_N", *_EXTERNAL, "head.stiffness_N_per_m", "frame.stiffness_N_per_m",
          "uplift.static_force_N", "initial.use_contact_force_input", "initial.contact_force_N")


def _rigid_wire_contact_force(d) -> float:
    k1, k2, f0 = d["head.stiffness_N_per_m"], d["frame.stiffness_N_per_m"], d["uplift.static_force_N"]
    return f0 * k1 / (k1 + k2)


class Pantograph(_fmislave.ModelSlave):
    """EN 50318 reference pantograph: two lumped masses on springs and dampers, static uplift on the frame."""

    description = ("pantocat pantograph: EN 50318:2002 two-mass reference pantograph (head and frame), "
                   "running at constant speed; the communication step is its time step")
    version = PANTOCAT_VERSION
    default_experiment = _pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "pantograph_fmu/parameters.toml"
    MODEL = "pantograph_fmu.model:PantographModel"
    VARIABLES = (
        Input("contact_force_N", _rigid_wire_contact_force,
              "contact force on the head at the END of the communication step (compression positive). "
              "With initial.use_contact_force_input true, its value at exitInitializationMode sets the initial "
              "state, at rest under that force; the start value is the static contact force against a rigid "
              "wire at the nominal height, F0 k1/(k1+k2), for the default parameters"),
        *(Input(name, 0.0, text + " (0 when not connected)") for name, text in _EXTERNAL.items()),
        Output("head_height_m", "head height, upwards from the nominal contact-wire height", STATIC),
        Output("head_velocity_m_per_s", "head velocity, upwards"),
        Output("frame_height_m", "frame height, upwards from the nominal contact-wire height", STATIC),
        Output("frame_velocity_m_per_s", "frame velocity, upwards"),
        Output("pantograph_position_m", "position along the track: run.start_position_m + speed (t - t_start)",
               ("run.start_position_m",)),
        Output("speed_m_per_s", "running speed, run.speed_kmh / 3.6", ("run.speed_kmh",)),
    )
