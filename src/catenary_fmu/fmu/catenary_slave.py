"""FMI 2.0 co-simulation slave ``Catenary``: maps FMI variables onto ``catenary_fmu``.

``pantocat.fmubuild`` (``make fmus``) copies this file into the FMU as
``resources/pantocat_catenary_<bundle id>.py`` (a module name no other FMU or build
uses) and fills in ``BUNDLE_ID``; the model packages travel in
``resources/python-bundle`` and are imported in isolation by ``modelkit.fmislave``.
Interface and behaviour: ``src/catenary_fmu/fmu/README.md``.

Keep module-level code free of file access: pythonfmu's native side executes this
file a second time on every instantiation, in the namespace of the first import.
"""
import importlib.util
import math
import sys
from pathlib import Path


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

MAX_SPANS = 20           # uplift_support_m[1..MAX_SPANS + 1] are declared; geometry.n_spans is limited to this
STEPPERS_KEPT = 4        # time steppers (one per communication step size) kept factorised
# Start value of head_height_m: the EN 50318 reference pantograph's head at rest under its
# initial.contact_force_N (116.4 N), (F0 - F)/k2 - F/k1 = 3.6/50 - 116.4/4200 m. A master that
# does not set the inputs before initialization (fmpy's SSP runner) starts the catenary in static
# contact with the head where that pantograph starts (tests/test_importers.py checks the two agree).
HEAD_AT_REST_M = 0.04428571428571428


def _support():
    """``modelkit/fmislave.py`` of this FMU's bundle, loaded once per process under a unique name.

    Every slave script carries this loader itself: it is what brings in the shared code.
    """
    name = f"_pantocat_fmislave_{BUNDLE_ID}"
    module = sys.modules.get(name)
    if module is None:
        path = Path(__file__).resolve().parent / "python-bundle" / "modelkit" / "fmislave.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return module


_fmislave = _support()
_pythonfmu = _fmislave.pythonfmu_for(Path(__file__).resolve().parent, BUNDLE_ID)

# Parameters that do not change the static state (so the initial outputs do not depend on them).
_DYNAMIC_ONLY = {"damping.rayleigh_mass_per_s", "damping.rayleigh_stiffness_s", "solver.integrator",
                 "solver.time_step_s", "solver.hht_alpha", "solver.max_active_set_iterations"}


class Catenary(_fmislave.slave_base(_pythonfmu)):
    """Finite-element simple catenary with bilinear droppers, steady arms and a moving penalty contact."""

    description = ("pantocat catenary: finite-element simple catenary (EN 50318:2002 reference by default) "
                   "with slack droppers and a moving penalty contact; the communication step is its time step")
    version = PANTOCAT_VERSION
    default_experiment = _pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "catenary_fmu/parameters.toml"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.active_set_iterations = 0
        self.steppers = _fmislave.StepSizeCache(STEPPERS_KEPT)
        self.state = None

        self.add_input("pantograph_position_m", 0.0,
                       "position of the pantograph along the track at the END of the communication step "
                       "(0 at the first support; the wires reach termination_length_m beyond the end supports)")
        self.add_input("head_height_m", HEAD_AT_REST_M,
                       "pantograph head height at the END of the communication step, upwards from the nominal "
                       "contact-wire height (the physics' datum); prescribed within the step. Its value at "
                       "exitInitializationMode places the head for the initial static contact; the start value is "
                       "where the EN 50318 reference pantograph starts (at rest under 116.4 N)")
        self.add_input("head_velocity_m_per_s", 0.0,
                       "pantograph head velocity; accepted but not used: the penalty contact law uses the head "
                       "position only")

        static = ["pantograph_position_m", "head_height_m"] + self._static_parameters()
        outputs = {
            "contact_force_N": "contact force at the end of the step (compression positive; 0 without contact)",
            "wire_height_m": "contact-wire height at the contact point, upwards from the nominal height",
            "uplift_m": "contact-wire uplift at the contact point relative to the static shape without pantograph",
            "lateral_position_m": "lateral position of the contact wire at the contact point (stagger plus "
                                  "lateral displacement)",
        }
        self.vr = {name: self.add_real_output(name, text, depends_on=static) for name, text in outputs.items()}
        self.add_discrete_output("active_set_iterations", lambda: self.active_set_iterations,
                                 "iterations of the step's dropper/contact active-set solve (0 at initialization)")
        supports = [self.add_real_output(f"uplift_support_m[{k}]",
                                         f"contact-wire uplift at support {k} (steady-arm registration point, "
                                         f"x = (k-1) * span_length_m) relative to the static shape; 0 for "
                                         f"k > support_count", depends_on=static)
                    for k in range(1, MAX_SPANS + 2)]
        self.first_support_vr = supports[0]  # consecutive: _publish writes them as one slice
        assert supports == list(range(supports[0], supports[0] + len(supports)))
        self.add_calculated_parameter("support_count", lambda: int(self.values["geometry.n_spans"]) + 1,
                                      "number of supports, n_spans + 1: uplift_support_m[k] exists for "
                                      "k <= support_count", depends_on=["geometry.n_spans"])
        self.add_parameters(limits={"geometry.n_spans": MAX_SPANS})

    def _static_parameters(self):
        names = []
        for name, entry in self.defaults.entries.items():
            if name in _DYNAMIC_ONLY:
                continue
            if isinstance(entry.value, list):
                names += [f"{name}[{i}]" for i in range(1, len(entry.value) + 1)]
            else:
                names.append(name)
        return names

    # -- the model -------------------------------------------------------------------------------
    def prepare(self):
        """Catenary (structure, static shape, stepper at solver.time_step_s) for the current parameters."""
        return self.model_for(self._build)

    def _build(self, p):
        if p["geometry.n_spans"] > MAX_SPANS:
            raise _fmislave.SlaveError(f"parameter 'geometry.n_spans' must be <= {MAX_SPANS} in this FMU "
                                       f"(got {p['geometry.n_spans']}): it declares {MAX_SPANS + 1} support outputs")
        catenary_fmu = self.bundle.import_module("catenary_fmu")
        initial = self.bundle.import_module("catenary_fmu.initial")
        geometry = self.bundle.import_module("catenary_fmu.geometry")
        model = catenary_fmu.build(p)
        lay = model.structure.layout
        self.arm_dofs = lay.dof(model.structure.arm_nodes, geometry.CONTACT_W)
        self.static_arms = model.shape.displacement[self.arm_dofs]
        self.x_range = (float(lay.x[0]), float(lay.x[-1]))
        self.statics = initial.StaticContactSolver(model)
        self.steppers = _fmislave.StepSizeCache(STEPPERS_KEPT, {model.scheme.h: model})
        self.info(f"catenary built: {lay.n_spans} spans, {model.structure.n_dofs} unknowns, wires from "
                  f"{self.x_range[0]:g} m to {self.x_range[1]:g} m; bundle {self.bundle.id} at {self.bundle.root}")
        return model

    def stepper(self, h: float):
        """The time stepper for communication step size ``h`` (its effective matrix depends on h)."""
        return self.steppers.get(h, self._new_stepper)

    def _new_stepper(self, h: float):
        if h > self.defaults.entry("solver.time_step_s").maximum:
            self.warn_once(f"h:{h}", f"communication step size {h} s is above solver.time_step_s's bound of "
                                     f"{self.defaults.entry('solver.time_step_s').maximum} s: the catenary's "
                                     f"waves are not resolved")
        integrators = self.bundle.import_module("modelkit.integrators")
        dynamics = self.bundle.import_module("catenary_fmu.dynamics")
        p, model = self.p, self.model
        scheme = integrators.GeneralizedAlpha.named(p["solver.integrator"], h, p["solver.hht_alpha"])
        dyn = dynamics.CatenaryDynamics(model.structure, model.shape, scheme, model.contact_stiffness,
                                        model.max_active_set_iterations)
        self.info(f"catenary stepper factorised for step size h = {h!r} s")
        return dyn

    def _position(self) -> float:
        x = self.values["pantograph_position_m"]
        lo, hi = self.x_range
        if not lo <= x <= hi:
            raise _fmislave.SlaveError(f"pantograph_position_m = {x!r} m lies outside the catenary "
                                       f"(wires from {lo:g} m to {hi:g} m)")
        return x

    def _head(self) -> float:
        head = self.values["head_height_m"]
        if not math.isfinite(head):
            raise _fmislave.SlaveError(f"head_height_m = {head!r} is not a finite number")
        return head

    def _publish(self, displacement, x, force, wire, uplift, lateral, iterations) -> None:
        values, vr = self.real_values, self.vr
        values[vr["contact_force_N"]] = float(force)
        values[vr["wire_height_m"]] = float(wire)
        values[vr["uplift_m"]] = float(uplift)
        values[vr["lateral_position_m"]] = float(lateral)
        self.active_set_iterations = int(iterations)
        first = self.first_support_vr
        values[first:first + self.arm_dofs.size] = (displacement[self.arm_dofs] - self.static_arms).tolist()

    def _publish_static(self, contact, x) -> None:
        d = contact.displacement
        wire = self.model.wire_height(d, x)
        self._publish(d, x, contact.force_N, wire, wire - contact.static_height_m,
                      self.model.lateral_position(d, x), 0)

    # -- BundledSlave ----------------------------------------------------------------------------
    def initial_outputs(self) -> None:
        self.prepare()
        x = self._position()
        self._publish_static(self.statics.solve(x, self._head()), x)

    def start(self) -> None:
        model = self.prepare()
        x = self._position()
        contact = self.statics.solve(x, self._head())
        self.state = model.state_at_rest(contact.displacement, contact_force=contact.force_N, contact_position=x)
        self._publish_static(contact, x)
        self.info(f"initial state: static shape{' in static contact' if contact.force_N > 0 else ''} at "
                  f"x = {x:g} m, contact force {contact.force_N:.3f} N")

    def advance(self, t: float, h: float) -> None:
        x, head = self._position(), self._head()
        dyn = self.stepper(h)
        try:
            state, contact = dyn.step(self.state, x, head, 0.0)  # prescribed head
        except self.bundle.import_module("catenary_fmu.dynamics").ContactSolveError as err:
            raise _fmislave.StepDiscarded(str(err)) from None  # a smaller step may settle
        self.state = state
        self._publish(state.displacement, x, contact.force_N, contact.wire_height_m, contact.uplift_m,
                      contact.lateral_position_m, contact.iterations)

    def capture(self):
        # A step never writes into a State's arrays (catenary_fmu.dynamics.State: a value), so the
        # saved state is the live one: no copies on the master's get/set in every iteration.
        return self.state, self.active_set_iterations

    def restore(self, saved) -> None:
        if saved is None:
            self.state = None
            return
        self.prepare()
        state, self.active_set_iterations = saved
        if isinstance(state, dict):  # deserialized
            state = self.bundle.import_module("catenary_fmu.dynamics").State(**state)
        self.state = state
