"""FMI 2.0 co-simulation slave ``PantographVehicle``: the variable table of
``pantograph_fmu.vehicle_model.PantographVehicleModel`` (the multibody pantograph on the rail vehicle).

``pantocat.fmubuild`` (``make fmus``) copies this file into the FMU as
``resources/pantocat_pantographvehicle_<bundle id>.py``, fills in ``BUNDLE_ID`` and writes
the bundle loader in; the model packages travel in ``resources/python-bundle`` and are
imported in isolation (``fmuruntime.bundle``). Interface and behaviour: ``PantographVehicle.md``
in this folder.

Keep module-level code free of file access: pythonfmu's native side executes this
file a second time on every instantiation, in the namespace of the first import.
"""


import importlib

BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()
_pythonfmu = _fmislave.pythonfmu
Input, Output, PARAMETERS = _fmislave.Input, _fmislave.Output, _fmislave.PARAMETERS

# the loads' inputs, named and described by the model's package (plain data: no numpy imported here)
_LOADS = importlib.import_module(f"_pantocat_bundle_{BUNDLE_ID}.pantograph_fmu.multibody.loads").DESCRIPTIONS

# what the initial state (at rest) depends on: every parameter, the contact force input, the contact point's
# lateral position and the loads
STATIC = (PARAMETERS, "contact_force_N", "lateral_position_m", *_LOADS)
_WHEELS = ("leading wheelset, left", "leading wheelset, right", "second wheelset, left", "second wheelset, right",
           "third wheelset, left", "third wheelset, right", "trailing wheelset, left", "trailing wheelset, right")


class PantographVehicle(_fmislave.ModelSlave):
    """The 160 km/h single-arm pantograph (planar multibody, joint friction) on a rail vehicle over irregular track."""

    description = ("pantocat pantograph-vehicle: a 160 km/h single-arm pantograph as a planar multibody system with "
                   "dry joint friction, on the roof of a rail vehicle (vertical dynamics, two-level suspension, "
                   "Hertzian wheel-rail contact) running at constant speed over seeded track irregularities; "
                   "switches for friction, vehicle and track")
    version = PANTOCAT_VERSION
    default_experiment = _pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "pantograph_fmu/multibody_parameters.toml"
    MODEL = "pantograph_fmu.vehicle_model:PantographVehicleModel"
    VARIABLES = (
        Input("contact_force_N", lambda d: d["initial.contact_force_N"],
              "contact force on the contact strip at the END of the communication step (compression positive). "
              "With initial.use_contact_force_input true, its value at exitInitializationMode sets the initial "
              "state, at rest under that force; start value initial.contact_force_N"),
        Input("lateral_position_m", 0.0,
              "lateral position of the contact point on the head, +y to the left (the catenary's "
              "lateral_position_m), at the END of the step: the contact force's lever on the head's left and "
              "right springs (the head rolls), and where the strip height head_height_m is taken"),
        *(Input(name, 0.0, text + ", at the END of the step (0 when not connected)") for name, text in _LOADS.items()),
        Output("head_height_m", "contact-strip height at the contact point (lateral_position_m, the head rolled), "
                                "upwards from the nominal contact-wire height (the base frame's mounting plane at "
                                "rest lies drive.nominal_working_height_m below it)", STATIC),
        Output("head_velocity_m_per_s", "contact-strip vertical velocity at the contact point, upwards"),
        Output("pantograph_position_m", "position along the track: run.start_position_m + speed (t - t_start)",
               ("run.start_position_m",)),
        Output("speed_m_per_s", "running speed, run.speed_kmh / 3.6", ("run.speed_kmh",)),
        Output("working_height_m", "contact-strip height above the base frame's mounting plane, in the base frame",
               STATIC),
        Output("lower_arm_angle_rad", "lower-arm angle against the horizontal (x towards z positive)", STATIC),
        Output("upper_arm_angle_rad", "upper-arm angle (knee towards head pivot) against the horizontal", STATIC),
        Output("head_pitch_rad", "head pitch angle against the horizontal (0: level)", STATIC),
        Output("base_height_m", "vertical displacement of the pantograph's base (roof) from its rest position on a "
                                "smooth track, upwards (0 with vehicle.enabled false)", STATIC),
        Output("base_velocity_m_per_s", "vertical velocity of the pantograph's base, upwards"),
        Output("base_pitch_rad", "pitch of the base (the car body's), in the pantograph's x-z sense", STATIC),
        Output("base_roll_rad", "roll of the base (the car body's), left side up positive", STATIC),
        Output("head_roll_rad", "roll of the head on its springs against the head support, left side up positive",
               STATIC),
        Output("suspension_force_left_N", "compression force of the head's left spring-damper (+y side)", STATIC),
        Output("suspension_force_right_N", "compression force of the head's right spring-damper", STATIC),
        Output("base_vertical_load_N", "vertical load of the pantograph on the roof (its base frame), downwards: "
                                       "weight, contact force and inertia", STATIC),
        Output("base_pitching_moment_Nm", "pitching moment of the pantograph on its base frame about the mounting "
                                          "point, in the pantograph's x-z sense", STATIC),
        Output("wheel_rail_force_N", lambda k: f"wheel-rail contact force of wheel {k} ({_WHEELS[k - 1]}), "
                                               "compression positive, 0 when lifted", STATIC, size=8),
    )
