"""FMI 2.0 co-simulation slave ``Catenary``: the variable table of ``catenary_fmu.model.CatenaryModel``.

``pantocat.fmubuild`` (``make fmus``) copies this file into the FMU as
``resources/pantocat_catenary_<bundle id>.py`` (a module name no other FMU or build
uses), fills in ``BUNDLE_ID`` and writes the bundle loader in; the model packages
travel in ``resources/python-bundle`` and are imported in isolation (``fmuruntime.bundle``).
Interface and behaviour: ``src/catenary_fmu/fmu/README.md``.

Keep module-level code free of file access: pythonfmu's native side executes this
file a second time on every instantiation, in the namespace of the first import.
"""


BUNDLE_ID = None         # set by pantocat.fmubuild in the FMU's copy of this file
PANTOCAT_VERSION = None  # likewise

MAX_SPANS = 20  # uplift_support_m[1..MAX_SPANS + 1] are declared; geometry.n_spans is limited to this
# Start value of head_height_m: the EN 50318 reference pantograph's head at rest under its
# initial.contact_force_N (116.4 N), (F0 - F)/k2 - F/k1 = 3.6/50 - 116.4/4200 m. A master that
# does not set the inputs before initialization (fmpy's SSP runner) starts the catenary in static
# contact with the head where that pantograph starts (tests/test_importers.py checks the two agree).
HEAD_AT_REST_M = 0.04428571428571428


# (pantocat.fmubuild writes the bundle loader here: _slave_support())


_fmislave = _slave_support()
_pythonfmu = _fmislave.pythonfmu
Input, Output, CalculatedParameter, PARAMETERS = (_fmislave.Input, _fmislave.Output, _fmislave.CalculatedParameter,
                                                  _fmislave.PARAMETERS)
STATIC = ("pantograph_position_m", "head_height_m", PARAMETERS)


class Catenary(_fmislave.ModelSlave):
    """Finite-element simple catenary with bilinear droppers, steady arms and a moving penalty contact."""

    description = ("pantocat catenary: finite-element simple catenary (EN 50318:2002 reference by default) "
                   "with slack droppers and a moving penalty contact; the communication step is its time step")
    version = PANTOCAT_VERSION
    default_experiment = _pythonfmu.DefaultExperiment(start_time=0.0, step_size=0.001)
    PARAMETER_FILE = "catenary_fmu/parameters.toml"
    MODEL = "catenary_fmu.model:CatenaryModel"
    LIMITS = {"geometry.n_spans": (MAX_SPANS, f"it declares {MAX_SPANS + 1} support outputs")}
    # Parameters that do not change the static state (so the initial outputs do not depend on them).
    DYNAMIC_PARAMETERS = frozenset({"damping.rayleigh_mass_per_s", "damping.rayleigh_stiffness_s",
                                    "solver.integrator", "solver.time_step_s", "solver.hht_alpha",
                                    "solver.max_active_set_iterations"})
    VARIABLES = (
        Input("pantograph_position_m", 0.0,
              "position of the pantograph along the track at the END of the communication step "
              "(0 at the first support; the wires reach termination_length_m beyond the end supports)"),
        Input("head_height_m", HEAD_AT_REST_M,
              "pantograph head height at the END of the communication step, upwards from the nominal "
              "contact-wire height (the physics' datum); prescribed within the step. Its value at "
              "exitInitializationMode places the head for the initial static contact; the start value is "
              "where the EN 50318 reference pantograph starts (at rest under 116.4 N)"),
        Input("head_velocity_m_per_s", 0.0,
              "pantograph head velocity; accepted but not used: the penalty contact law uses the head "
              "position only"),
        Output("contact_force_N", "contact force at the end of the step (compression positive; 0 without contact)",
               STATIC),
        Output("wire_height_m", "contact-wire height at the contact point, upwards from the nominal height", STATIC),
        Output("uplift_m", "contact-wire uplift at the contact point relative to the static shape without "
               "pantograph", STATIC),
        Output("lateral_position_m", "lateral position of the contact wire at the contact point (stagger plus "
               "lateral displacement)", STATIC),
        Output("active_set_iterations", "iterations of the step's dropper/contact active-set solve (0 at "
               "initialization)", kind="Integer"),
        Output("uplift_support_m", lambda k: f"contact-wire uplift at support {k} (steady-arm registration point, "
                                             f"x = (k-1) * span_length_m) relative to the static shape; 0 for "
                                             f"k > support_count", STATIC, size=MAX_SPANS + 1),
        CalculatedParameter("support_count", lambda values: int(values["geometry.n_spans"]) + 1,
                            "number of supports, n_spans + 1: uplift_support_m[k] exists for k <= support_count",
                            ("geometry.n_spans",)),
    )
