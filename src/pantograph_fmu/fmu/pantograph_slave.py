"""FMI 2.0 co-simulation slave ``Pantograph``: maps FMI variables onto ``pantograph_fmu.lumped``.

``pantocat.fmubuild`` (``make fmus``) copies this file into the FMU as
``resources/pantocat_pantograph_<bundle id>.py``, fills in ``BUNDLE_ID`` and writes
the bundle loader in; the model packages travel in ``resources/python-bundle`` and are
imported in isolation (``modelkit.bundle``). Interface and behaviour: ``src/pantograph_fmu/fmu/README.md``.

Keep module-level code free of file access: pythonfmu's native side executes this
file a second time on every instantiation, in the namespace of the first import.
"""
import math


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

STEPPERS_KEPT = 4


# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()
_pythonfmu = _fmislave.pythonfmu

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

_STATIC = ["contact_force_N", *_EXTERNAL, "head.stiffness_N_per_m", "frame.stiffness_N_per_m",
           "uplift.static_force_N", "initial.use_contact_force_input", "initial.contact_force_N"]


class Pantograph(_fmislave.BundledSlave):
    """EN 50318 reference pantograph: two lumped masses on springs and dampers, static uplift on the frame."""

    description = ("pantocat pantograph: EN 50318:2002 two-mass reference pantograph (head and frame), "
                   "running at constant speed; the communication step is its time step")
    version = PANTOCAT_VERSION
    default_experiment = _pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "pantograph_fmu/parameters.toml"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.steppers = _fmislave.StepSizeCache(STEPPERS_KEPT)
        self.state = None

        d = self.defaults
        k1, k2, f0 = d["head.stiffness_N_per_m"], d["frame.stiffness_N_per_m"], d["uplift.static_force_N"]
        self.add_input("contact_force_N", f0 * k1 / (k1 + k2),
                       "contact force on the head at the END of the communication step (compression positive). "
                       "Its value at exitInitializationMode sets the initial state, at rest under that force, unless "
                       "initial.use_contact_force_input is false; the start value is the static contact force "
                       "against a rigid wire at the nominal height, F0 k1/(k1+k2), for the default parameters")
        for name, text in _EXTERNAL.items():
            self.add_input(name, 0.0, text + " (0 when not connected)")
        outputs = [
            ("head_height_m", "head height, upwards from the nominal contact-wire height", _STATIC),
            ("head_velocity_m_per_s", "head velocity, upwards", []),
            ("frame_height_m", "frame height, upwards from the nominal contact-wire height", _STATIC),
            ("frame_velocity_m_per_s", "frame velocity, upwards", []),
            ("pantograph_position_m", "position along the track: run.start_position_m + speed (t - t_start)",
             ["run.start_position_m"]),
            ("speed_m_per_s", "running speed, run.speed_kmh / 3.6", ["run.speed_kmh"]),
        ]
        self.vr = {name: self.add_real_output(name, text, depends_on=depends_on) for name, text, depends_on in outputs}
        self.add_parameters()

    # -- the model -------------------------------------------------------------------------------
    def prepare(self):
        return self.model_for(self._build)

    def _build(self, p):
        self.lumped = self.bundle.import_module("pantograph_fmu.lumped")
        self.steppers = _fmislave.StepSizeCache(STEPPERS_KEPT)
        self.speed_m_per_s, self.start_position_m = p["run.speed_kmh"] / 3.6, p["run.start_position_m"]
        return self.lumped.LumpedPantograph.from_parameters(p)

    def stepper(self, h: float):
        return self.steppers.get(h, self._new_stepper)

    def _new_stepper(self, h: float):
        integrators = self.bundle.import_module("modelkit.integrators")
        scheme = integrators.GeneralizedAlpha.named(self.p["solver.integrator"], h, self.p["solver.hht_alpha"])
        return self.lumped.PantographDynamics(self.model, scheme)

    def _force(self) -> float:
        force = self.values["contact_force_N"]
        if not math.isfinite(force):
            raise _fmislave.SlaveError(f"contact_force_N = {force!r} is not a finite number")
        return force

    def _external(self):
        """The external load of the inputs (None when they are all zero, the EN 50318 case)."""
        values = [self.values[name] for name in _EXTERNAL]
        if not any(values):
            return None
        for name, value in zip(_EXTERNAL, values):
            if not math.isfinite(value):
                raise _fmislave.SlaveError(f"{name} = {value!r} is not a finite number")
        return self.model.external_load(*values)

    def _publish(self, t: float) -> None:
        s, speed = self.state, self.speed_m_per_s
        values, vr = self.real_values, self.vr
        values[vr["head_height_m"]] = float(s.position[0])
        values[vr["head_velocity_m_per_s"]] = float(s.velocity[0])
        values[vr["frame_height_m"]] = float(s.position[1])
        values[vr["frame_velocity_m_per_s"]] = float(s.velocity[1])
        values[vr["pantograph_position_m"]] = float(self.start_position_m + speed * (t - self.start_time))
        values[vr["speed_m_per_s"]] = float(speed)

    def _at_rest(self):
        import numpy as np  # (a requirement of the bundle, checked when prepare() imported the model)

        force = self._force() if self.p["initial.use_contact_force_input"] else self.p["initial.contact_force_N"]
        external = self._external()
        return self.lumped.PantographState(self.model.static_position(force, external), np.zeros(2), np.zeros(2),
                                           force, external=external)

    # -- BundledSlave ----------------------------------------------------------------------------
    def initial_outputs(self) -> None:
        self.prepare()
        self.state = self._at_rest()
        self._publish(self.start_time)

    def start(self) -> None:
        self.prepare()
        self.state = self._at_rest()
        self._publish(self.start_time)
        self.info(f"initial state: at rest under a contact force of {self.state.contact_force:.3f} N, head at "
                  f"{self.state.position[0]:.6f} m")

    def advance(self, t: float, h: float) -> None:
        self.state = self.stepper(h).step(self.state, self._force(), self._external())
        self._publish(t + h)

    def capture(self):
        # A step makes new arrays and never writes into a state's (pantograph_fmu.lumped.PantographState:
        # a value), so the saved state is the live one.
        return self.state

    def restore(self, state) -> None:
        if state is None:
            self.state = None
            return
        self.prepare()
        if isinstance(state, dict):  # deserialized (without ``packed``: the arrays are no views of one)
            state = self.lumped.PantographState(state["position"], state["velocity"], state["acceleration"],
                                                state["contact_force"], external=state["external"])
        self.state = state
