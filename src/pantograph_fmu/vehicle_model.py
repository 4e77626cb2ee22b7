"""The multibody pantograph on the rail vehicle over the track, as a co-simulation component sees it
(the ``modelkit.model`` protocol).

One model: the rail vehicle (``vehicle.py``) runs at ``run.speed_kmh`` over the two rails'
profiles (``track.py``; the leading wheelset at the pantograph's position along the track plus
its distance ahead), and its car body's bounce and pitch move the base of the planar multibody
pantograph (``multibody/``) on the roof (``Vehicle.base_motion``). The pantograph loads the car
body back (``vehicle.pantograph_reaction``): its load on the base by the balance of momentum
(``multibody.model.ground_load``: vertical and longitudinal force, pitching moment; and the head
suspension's rolling moment), less the load at rest at the start (the vehicle's equilibrium carries
the pantograph standing), held over the next vehicle step. One step behind (1 ms against the car
body's 0.8-1.3 Hz modes) keeps the vehicle's step a function of the state it starts from, which a
fixed-point iteration repeats without stepping the vehicle again.

Catenary side, as the EN 50318 Pantograph FMU: input ``contact_force_N`` (end of step), outputs
``head_height_m`` and ``head_velocity_m_per_s`` of the contact strip, upwards from the nominal
contact-wire height, ``pantograph_position_m`` and ``speed_m_per_s``. The datum: the base
frame's mounting plane at rest (vehicle at rest on a smooth track) lies
``drive.nominal_working_height_m`` below the nominal contact-wire height, so a head at the
nominal working height is at the nominal wire height, under the nominal static force.

The head rolls on its left and right springs (``head_roll.py``) under the contact force at
``lateral_position_m`` (the catenary's stagger output, end of step), the input
``head_rolling_moment_Nm`` and the car body's roll; ``head_height_m`` is the strip's height at
the contact point. The electromagnetic FMU's loads have inputs of their own
(``head_electromagnetic_force_N``, ``frame_electromagnetic_force_N``), since the aerodynamic
FMU's outputs already feed the ``head_force_z_N`` ... inputs.

Switches: ``friction.enabled`` (joint friction), ``vehicle.enabled`` (false: the base stays
fixed and the vehicle is not stepped), ``vehicle.pantograph_reaction``, ``track.smooth`` (flat
rails), ``track.seed``.

A step is one compiled call (``step_kernel.model_step``: the vehicle, the base's motion, the
pantograph, the roll, the base load and the outputs), and the state one array in a named tuple
(``RunningPantographVehicle``); the initial state is found here in Python (statics) and packed.

>>> from pantograph_fmu.multibody.pantograph import default_parameters
>>> model = PantographVehicleModel.from_parameters(default_parameters(), log=None)
>>> state = model.initial_state(dict.fromkeys(INPUTS, 0.0), t=0.0)   # at rest under initial.contact_force_N
>>> round(model.outputs(state)["working_height_m"], 3)                 # 4 cm above the nominal, under 107.93 N
1.741
>>> model.outputs(model.step(state, {**dict.fromkeys(INPUTS, 0.0), "contact_force_N": 107.93}, 0.0, 1e-3)
...               )["pantograph_position_m"]                           # 160 km/h for 1 ms
0.044444444444444446
"""
from __future__ import annotations

import math
from functools import lru_cache
from operator import itemgetter
from typing import NamedTuple

import numpy as np

from modelkit.errors import ModelError
from modelkit.integrators import GeneralizedAlpha
from modelkit.model import StepMayShrink, StepSizeCache

from . import step_kernel as kernel
from .head_roll import HeadRoll
from .multibody.integrator import ConvergenceError, State, Stepper, scheme_parameters, static_equilibrium
from .multibody.loads import ELECTROMAGNETIC_INPUTS, EXTERNAL_INPUTS as EXTERNAL_LOADS, ROLLING_MOMENT_INPUT
from .multibody.pantograph import Pantograph, build, static_characteristic
from .track import TabulatedTrack, TrackProfile
from .vehicle import Vehicle, VehicleState, at_rest_on

STEPPERS_KEPT = 4
# External loads on the pantograph (the force-table FMUs' outputs), the multibody system's input names
# (``multibody.loads``): x along the pantograph's x axis (from the lower-arm pivot towards the knee), z upwards,
# at the centre of mass.
EXTERNAL_INPUTS = tuple(EXTERNAL_LOADS)
LOAD_INPUTS = (*EXTERNAL_INPUTS, *ELECTROMAGNETIC_INPUTS)
# The head's roll coordinate's inputs (out of the chain's plane).
ROLL_INPUTS = ("lateral_position_m", ROLLING_MOMENT_INPUT)
INPUTS = ("contact_force_N", *EXTERNAL_INPUTS, *ELECTROMAGNETIC_INPUTS, *ROLL_INPUTS)
WHEELS = kernel.WHEELS
RAIL_SLOPE_STEP_M = 1e-3    # central difference of the rail profile (shortest wavelength 3 m: error ~ 1e-7)
VEHICLE_TOLERANCE_M, VEHICLE_MAX_ITERATIONS = 1e-13, 30     # vehicle.step's defaults


@lru_cache(maxsize=8)
def _layout(sizes: tuple[int, int, int]) -> kernel.Layout:
    return kernel.Layout(*sizes)


class RunningPantographVehicle(NamedTuple):
    """The pantograph's and the vehicle's motion at a time, how it was reached, and its outputs, in one
    array (``step_kernel.Layout``: a step is one compiled call that writes a new one), and the time the
    run started. A named tuple of values: a step makes a new one. The parts by name are views into it."""
    values: np.ndarray
    sizes: tuple[int, int, int]     # the pantograph's coordinates, constraints and joints: the layout
    vehicle_on: bool
    time_s: float
    start_time_s: float
    beyond_range_m: float = 0.0     # an initial state under a force outside the working range: see initial_state

    def part(self, part: int) -> np.ndarray:
        return self.values[_layout(self.sizes).slice(part)]

    @property
    def pantograph(self) -> State:
        return State(self.time_s, *(self.part(k) for k in (kernel.Q, kernel.V, kernel.ACC, kernel.ALG, kernel.LAM,
                                                            kernel.TAU)))

    @property
    def vehicle(self) -> VehicleState | None:
        """None when switched off (vehicle.enabled false)."""
        if not self.vehicle_on:
            return None
        return VehicleState(self.time_s, *(self.part(k) for k in (kernel.VEHICLE_Q, kernel.VEHICLE_V,
                                                                   kernel.VEHICLE_A, kernel.VEHICLE_LOAD)))

    @property
    def rail_heights_m(self) -> np.ndarray | None:
        """Under each wheel, at time_s (None without the vehicle)."""
        return self.part(kernel.RAILS) if self.vehicle_on else None

    @property
    def contact_force_N(self) -> float:
        """The contact force the state was reached under (end of step)."""
        return float(self.part(kernel.FORCE)[0])

    @property
    def lateral_position_m(self) -> float:
        """The contact point's lateral position the state was reached with."""
        return float(self.part(kernel.LATERAL)[0])

    @property
    def lateral_velocity_m_per_s(self) -> float:
        """Its mean rate over the step (the stagger's slope times the speed)."""
        return float(self.part(kernel.LATERAL_RATE)[0])

    @property
    def head_roll(self) -> np.ndarray:
        """The head's roll (head_roll's state array)."""
        return self.part(kernel.ROLL)

    @property
    def base_load(self) -> np.ndarray:
        """The pantograph's load on the base (Fx, Fz, M, M_roll) less at_rest_load (the car body's over the
        next step with vehicle.pantograph_reaction)."""
        return self.part(kernel.BASE_LOAD)

    @property
    def at_rest_load(self) -> np.ndarray:
        """That load in the initial state."""
        return self.part(kernel.AT_REST_LOAD)


def _finite(inputs, name: str) -> float:
    value = inputs[name]
    if not math.isfinite(value):
        raise ModelError(f"{name} = {value!r} is not a finite number")
    return value


def _finite_values(inputs, names) -> list:
    """The inputs' values by name, refused with the name of one that is not a finite number."""
    values = [inputs[name] for name in names]
    if not all(map(math.isfinite, values)):
        for name in names:
            _finite(inputs, name)
    return values


def _placed_on(q: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Body coordinates (x, z, θ) given in the base frame, moved rigidly with the base's pose (x, z, θ)."""
    bodies = q.reshape(-1, 3).copy()
    c, s = math.cos(pose[2]), math.sin(pose[2])
    x, z = bodies[:, 0].copy(), bodies[:, 1]
    bodies[:, 0] = pose[0] + c * x - s * z
    bodies[:, 1] = pose[1] + s * x + c * z
    bodies[:, 2] += pose[2]
    return bodies.reshape(-1)


def _moving_with(q: np.ndarray, pose: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Body velocities of bodies at ``q`` carried rigidly by the base at ``pose`` moving at ``velocity``."""
    bodies = q.reshape(-1, 3)
    v = np.empty_like(bodies)
    v[:, 0] = velocity[0] - velocity[2] * (bodies[:, 1] - pose[1])
    v[:, 1] = velocity[1] + velocity[2] * (bodies[:, 0] - pose[0])
    v[:, 2] = velocity[2]
    return v.reshape(-1)


class PantographVehicleModel:
    """The pantograph (stepper with friction on or off), the vehicle and the track, and the arrays of the
    compiled step (``step_kernel``)."""

    def __init__(self, pantograph: Pantograph, vehicle: Vehicle, track: TrackProfile, p):
        self.p, self.pantograph, self.vehicle, self.track = p, pantograph, vehicle, track
        self.rails = TabulatedTrack(track, p["track.table_spacing_m"])
        self.wheel_of_wheelset = np.arange(WHEELS) // 2
        self.vehicle_enabled = bool(p["vehicle.enabled"])
        self.reaction_enabled = self.vehicle_enabled and bool(p["vehicle.pantograph_reaction"])
        self.roll = HeadRoll.from_parameters(p)
        self.speed_m_per_s, self.start_position_m = p["run.speed_kmh"] / 3.6, p["run.start_position_m"]
        self.hht_alpha = p["solver.hht_alpha"]
        self.stepper = Stepper(pantograph.system, scheme_parameters("hht", hht_alpha=self.hht_alpha),
                               friction=pantograph.friction)
        self.schemes = StepSizeCache(STEPPERS_KEPT)     # modelkit's HHT-α by step: the vehicle's, the roll's
        s = pantograph.system
        contact = s.input_index("contact_force_N")
        self.head_body, self.contact_offset = int(s.force_body[contact]), s.force_s[contact].copy()
        self.lower_arm, self.upper_arm = s.body("lower_arm"), s.body("upper_arm")
        self._input_template = pantograph.inputs(0.0)           # the drive torque
        self._contact_input = s.input_index("contact_force_N")
        self._load_inputs = np.array([s.input_index(name) for name in LOAD_INPUTS])
        # every input but the drive comes from outside the pantograph and its base (wire, air, field)
        self.from_outside = np.array([name != "drive_torque_Nm" for name in s.input_names])
        suspension = [i for i, name in enumerate(s.spring_names) if name.startswith("suspension_")]
        self.suspension = np.array(suspension, np.int64)
        self.nominal_height_m = p["drive.nominal_working_height_m"]
        self._range = {}   # external loads -> the static force and stiffness at the ends of the working range
        self._at_rest = None        # (t, rails, vehicle at rest): _vehicle_at_rest's last
        self._compile_arrays()

    def _compile_arrays(self) -> None:
        """The compiled step's arguments that do not change from step to step, and its workspace."""
        s, v, roll = self.pantograph.system, self.vehicle, self.roll
        self.sizes = (s.coordinate_count, s.constraint_count, s.friction_count)
        self.layout = _layout(self.sizes)
        constants = np.zeros(kernel.CONSTANTS)
        for index, value in ((kernel.SPEED_M_PER_S, self.speed_m_per_s), (kernel.START_POSITION_M, self.start_position_m),
                             (kernel.WHEELSET_AHEAD_M, v.leading_wheelset_ahead_m),
                             (kernel.STATIC_DEFLECTION_M, v.static_deflection_m), (kernel.HERTZ_G, v.hertz_G_m_per_N23),
                             (kernel.STATIC_WHEEL_LOAD_N, v.static_wheel_load_N), (kernel.ROOF_HEIGHT_M, v.roof_height_m),
                             (kernel.KNEE_SIGN, v.knee_sign), (kernel.ROLL_INERTIA, roll.inertia_kgm2),
                             (kernel.ROLL_STIFFNESS, roll.stiffness_Nm_per_rad),
                             (kernel.ROLL_DAMPING, roll.damping_Nms_per_rad),
                             (kernel.ROLL_HALF_SPACING_M, roll.half_spacing_m),
                             (kernel.NOMINAL_HEIGHT_M, self.nominal_height_m),
                             (kernel.CONTACT_X_M, self.contact_offset[0]), (kernel.CONTACT_Z_M, self.contact_offset[1]),
                             (kernel.CREEP, self.stepper.creep), (kernel.TOLERANCE_M, self.stepper.tolerance_m),
                             (kernel.VEHICLE_TOLERANCE_M, VEHICLE_TOLERANCE_M),
                             (kernel.TABLE_SPACING_M, self.rails.spacing_m)):
            constants[index] = value
        settings = np.zeros(kernel.SETTINGS, np.int64)
        for index, value in ((kernel.HEAD_BODY, self.head_body), (kernel.LOWER_ARM, self.lower_arm),
                             (kernel.UPPER_ARM, self.upper_arm), (kernel.CONTACT_INPUT, self._contact_input),
                             (kernel.VEHICLE_ON, self.vehicle_enabled), (kernel.REACTION_ON, self.reaction_enabled),
                             (kernel.MAX_ITERATIONS, self.stepper.max_iterations),
                             (kernel.VEHICLE_MAX_ITERATIONS, VEHICLE_MAX_ITERATIONS)):
            settings[index] = value
        self.constants, self.settings = constants, settings
        p = self.stepper.scheme
        self.pantograph_scheme = np.array([p.alpha_m, p.alpha_f, p.beta, p.gamma])
        self._model_arrays = (self.layout.offsets, constants, settings, self._input_template,
                              self._load_inputs.astype(np.int64), self.from_outside, self.suspension, v.mass_kg,
                              v.damping_Ns_per_m, v.stiffness_N_per_m, v.contact_rows, v.roof_row,
                              v.wheel_rail.astype(np.int64), self.wheel_of_wheelset.astype(np.int64),
                              np.ascontiguousarray(v.wheel_delay_m[::2]))
        size = s.coordinate_count + s.constraint_count + len(self.stepper.friction_joints)   # the Newton system
        # the first iteration matrix of the last step (its LU, pivots and sticking joints), for a repeat
        self._first_factor = (np.empty((size, size)), np.empty(size, np.int64),
                              np.empty(len(self.stepper.friction_joints), np.bool_))
        self._last_step = None    # (start values, t, h, result values) of the last step made
        self._inputs = itemgetter(*INPUTS)
        self._spring_arrays = (s.spring_a, s.spring_b, s.spring_sa, s.spring_sb, s.spring_k, s.spring_c,
                               s.spring_free_m, self.suspension)
        self._output_slice = self.layout.slice(kernel.OUTPUT)

    @classmethod
    def from_parameters(cls, p, log) -> "PantographVehicleModel":
        try:  # the builders name the parameter that is wrong
            pantograph = build(p)
            vehicle = Vehicle.from_parameters(p)     # checked even when switched off
            track = TrackProfile.from_parameters(p)
        except ValueError as err:
            raise ModelError(str(err)) from None
        if log is not None:
            log.info(f"multibody pantograph built: drive torque {pantograph.drive_torque_Nm:.1f} N m at "
                     f"{p['drive.nominal_working_height_m']} m, friction {'on' if pantograph.friction else 'off'}, "
                     f"vehicle {'on' if p['vehicle.enabled'] else 'off (fixed base)'}, "
                     f"track {'smooth' if p['track.smooth'] else 'irregular, seed %d' % p['track.seed']}")
        return cls(pantograph, vehicle, track, p)

    # -- pieces -------------------------------------------------------------------------------------
    def position_m(self, time_s: float, start_time_s: float) -> float:
        return self.start_position_m + self.speed_m_per_s * (time_s - start_time_s)

    def rail_heights_m(self, position_m: float) -> np.ndarray:
        """Each wheel's rail height (8,), wheels as ``Vehicle.contact_rows`` (wheelset i // 2, left then right)."""
        v = self.vehicle
        wheelsets = position_m + v.leading_wheelset_ahead_m - v.wheel_delay_m[::2]
        return self.rails.heights_m(wheelsets)[v.wheel_rail, self.wheel_of_wheelset]

    def base_motion(self, vehicle: VehicleState | None):
        """The base's pose and velocity (``Vehicle.base_motion``; at rest at 0 without the vehicle)."""
        if vehicle is None:
            return np.zeros(3), np.zeros(3)
        return self.vehicle.base_motion(vehicle.q, vehicle.v)

    def working_range_forces(self, u: np.ndarray):
        """(top, bottom) static contact force [N] at the ends of the working range under the external
        loads in ``u`` (level base), and (top, bottom) static stiffness -dF/dW [N/m] there. The loads
        shift the range's forces (the air's lift by some 25 N at 160 km/h), so they are found for the
        loads at hand, once for each."""
        key = tuple(u[self._load_inputs])
        found = self._range.get(key)
        if found is None:
            low, high, dw = self.p["working_range.lowest_m"], self.p["working_range.highest_m"], 1e-3
            forces, _ = static_characteristic(self.pantograph, [low, low + dw, high - dw, high], u,
                                              friction_widths=False)
            found = ((float(forces[3]), float(forces[0])),
                     (float(forces[2] - forces[3]) / dw, float(forces[0] - forces[1]) / dw))
            if len(self._range) > 16:   # an initialization loop may try a few loads; keep memory bounded
                self._range.clear()
            self._range[key] = found
        return found

    def _vehicle_at_rest(self, t: float) -> tuple[np.ndarray | None, VehicleState | None]:
        """The rail heights under the wheels at the start position and the vehicle at rest on them at ``t``
        (``vehicle.at_rest_on``; None, None without the vehicle): the same for every force and load an
        initialization loop tries, so found once for each ``t``."""
        if not self.vehicle_enabled:
            return None, None
        if self._at_rest is None or self._at_rest[0] != t:
            x, dx = self.position_m(t, t), RAIL_SLOPE_STEP_M
            rails = self.rail_heights_m(x)
            rate = (self.rail_heights_m(x + dx) - self.rail_heights_m(x - dx)) / (2 * dx) * self.speed_m_per_s
            self._at_rest = (t, rails, at_rest_on(self.vehicle, rails, time_s=t, rail_velocities_m_per_s=rate))
        return self._at_rest[1], self._at_rest[2]

    def _pantograph_inputs(self, inputs, force_N: float):
        """The pantograph's input vector under ``force_N``, and the lateral position and rolling moment."""
        *loads, lateral_m, moment_Nm = _finite_values(inputs, (*LOAD_INPUTS, *ROLL_INPUTS))
        u = self._input_template.copy()
        u[self._contact_input] = force_N
        u[self._load_inputs] = loads
        return u, lateral_m, moment_Nm

    def _base_load(self, pantograph: State, u: np.ndarray, pose: np.ndarray, head_roll: np.ndarray) -> np.ndarray:
        """The pantograph's load on its base (Fx, Fz, M about the mounting point, M_roll): ``step_kernel.base_load``."""
        s, roll, load = self.pantograph.system, self.roll, np.empty(4)
        kernel.base_load(pantograph.q, pantograph.acceleration, u, self.from_outside, pose, head_roll,
                         roll.stiffness_Nm_per_rad, roll.damping_Nms_per_rad, s.mass_diagonal, s.gravity_force,
                         s.force_body, s.force_s, s.force_dir, s.torque_a, s.torque_b, load)
        return load

    @staticmethod
    def _body_roll(vehicle: VehicleState | None):
        """The car body's roll angle, rate and acceleration (the head support's: the frame is stiff laterally)."""
        if vehicle is None:
            return 0.0, 0.0, 0.0
        roll = kernel.BODY_ROLL
        return float(vehicle.q[roll]), float(vehicle.v[roll]), float(vehicle.a[roll])

    # -- the protocol -------------------------------------------------------------------------------
    def initial_state(self, inputs, t: float) -> RunningPantographVehicle:
        """At rest: the vehicle on the rails at the start position (moving quasi-statically with them, see
        ``vehicle.at_rest_on``), the pantograph carried by its base in static equilibrium (friction free, so every joint sticks) under the contact force, the input
        (``initial.use_contact_force_input``) or ``initial.contact_force_N``, and the external loads.

        The equilibrium is found on a level base and moved with the base's static pose; with the car
        body pitched (about 1e-4 rad on an irregular track) gravity is then off by that angle, which
        the consistent initial accelerations absorb.

        A master solving the initialization loop may try any force, and a force outside what the
        working range holds (65-137 N for the defaults) has no equilibrium: the state is then the one
        at the end of the range, and its heights continue linearly beyond it (``beyond_range_m``, by the
        static stiffness there), so that the loop stays smooth and monotone; a step from such a state is
        refused."""
        force = _finite(inputs, "contact_force_N") if self.p["initial.use_contact_force_input"] \
            else self.p["initial.contact_force_N"]
        u, lateral_m, moment_Nm = self._pantograph_inputs(inputs, force)
        (top_N, bottom_N), (top_k, bottom_k) = self.working_range_forces(u)
        held = min(max(force, top_N), bottom_N)
        beyond_m = (held - force) / (top_k if force < top_N else bottom_k) if held != force else 0.0
        u[self._contact_input] = held
        rails, vehicle = self._vehicle_at_rest(t)
        pose, velocity = self.base_motion(vehicle)
        s = self.pantograph.system
        try:
            q, _ = static_equilibrium(s, s.reference_q, u)
        except ConvergenceError as err:
            raise ModelError(f"no static equilibrium of the pantograph under contact_force_N = {held} N: {err}") \
                from None
        height = self._contact_point(q)[0][1]
        low, high = self.p["working_range.lowest_m"], self.p["working_range.highest_m"]
        if not low - 1e-9 <= height <= high + 1e-9:
            raise ModelError(f"under a contact force of {force} N the pantograph would stand at {height:.3f} m, "
                             f"outside its working range {low}-{high} m (working_range.*)")
        q = _placed_on(q, pose)
        state = self.stepper.initial_state(q, _moving_with(q, pose, velocity), u, time_s=t, base_pose=pose,
                                           base_velocity=velocity)
        roll = self.roll.at_rest(self.roll.load_Nm(lateral_m, held, moment_Nm, self._body_roll(vehicle)[2]))
        layout = self.layout
        values = np.zeros(layout.size)
        for part, value in ((kernel.Q, state.q), (kernel.V, state.v), (kernel.ACC, state.acceleration),
                            (kernel.ALG, state.algorithmic_acceleration), (kernel.LAM, state.multipliers_N),
                            (kernel.TAU, state.friction_torque_Nm), (kernel.ROLL, roll),
                            (kernel.AT_REST_LOAD, self._base_load(state, u, pose, roll)),
                            (kernel.FORCE, force), (kernel.LATERAL, lateral_m)):
            values[layout.slice(part)] = value
        if vehicle is not None:
            for part, value in ((kernel.VEHICLE_Q, vehicle.q), (kernel.VEHICLE_V, vehicle.v),
                                (kernel.VEHICLE_A, vehicle.a), (kernel.VEHICLE_LOAD, vehicle.contact_load_N),
                                (kernel.RAILS, rails)):
                values[layout.slice(part)] = value
        kernel.fill_outputs(values, layout.offsets, self.constants, self.settings, t, t, float(beyond_m), pose,
                            velocity, self.vehicle.contact_rows, *self._spring_arrays)
        return RunningPantographVehicle(values, self.sizes, self.vehicle_enabled, t, t, float(beyond_m))

    def step(self, state: RunningPantographVehicle, inputs, t: float, h: float) -> RunningPantographVehicle:
        if state.beyond_range_m:
            raise ModelError(f"the pantograph cannot start under a contact force of {state.contact_force_N} N "
                             f"(contact_force_N, initial.contact_force_N): it would stand "
                             f"{abs(state.beyond_range_m):.3f} m {'above' if state.beyond_range_m > 0 else 'below'} "
                             f"its working range (working_range.*)")
        start, last = state.values, self._last_step
        # a step repeated from the same state, time and step (a fixed-point iteration): the vehicle's part
        # and the pantograph's first iteration matrix are the last step's
        reuse = last is not None and last[0] is start and last[1] == t and last[2] == h
        self._last_step = None
        arguments = self.kernel_arguments(state, inputs, t, h, last[3] if reuse else None)
        status = kernel.model_step(*arguments)
        if status == kernel.TRACK_NOT_COVERED:
            self.rail_heights_m(self.position_m(t + h, state.start_time_s))     # extends the table
            arguments = self.kernel_arguments(state, inputs, t, h, None)
            status = kernel.model_step(*arguments)
        new = arguments[kernel.NEW_STATE_ARGUMENT]
        if status > 0:
            _finite(inputs, INPUTS[status - 1])
        elif status == kernel.VEHICLE_FAILED:
            raise StepMayShrink(f"vehicle step at t = {state.time_s:.6f} s did not converge")
        elif status == kernel.PANTOGRAPH_FAILED:
            raise StepMayShrink(f"step at t = {state.time_s:.6f} s did not converge in "
                                f"{self.stepper.max_iterations} iterations")
        self._last_step = (start, t, h, new)
        return RunningPantographVehicle(new, self.sizes, self.vehicle_enabled, state.time_s + h, state.start_time_s)

    def kernel_arguments(self, state: RunningPantographVehicle, inputs, t: float, h: float,
                         repeating: np.ndarray | None = None) -> tuple:
        """The arguments of ``step_kernel.model_step`` for a step from ``state`` (into a new array);
        ``repeating``: the state the last step from ``state`` with this ``h`` made, whose vehicle part and
        first iteration matrix are then reused."""
        scheme = self.schemes.get(h, lambda step: GeneralizedAlpha.named("hht", step, self.hht_alpha))
        rails = self.rails
        return (state.values, np.array(self._inputs(inputs), float), t, h, scheme.h, scheme.alpha_m, scheme.alpha_f,
                scheme.beta, scheme.gamma, self.pantograph_scheme, state.time_s + h, state.start_time_s,
                np.empty(self.layout.size), state.values if repeating is None else repeating, repeating is not None,
                *self._model_arrays, rails.heights, rails.slopes, rails.first_node, *self._first_factor,
                *self.stepper.system_arrays)

    def _contact_point(self, q: np.ndarray, v: np.ndarray | None = None):
        """Position (x, z) of the contact strip and its vertical velocity (``step_kernel.contact_point``)."""
        x, z, rate = kernel.contact_point(q, q if v is None else v, self.head_body, self.contact_offset[0],
                                          self.contact_offset[1])
        return (x, z), (None if v is None else rate)

    def outputs(self, state: RunningPantographVehicle) -> dict:
        values = state.values[self._output_slice].tolist()
        out = dict(zip(kernel.OUTPUTS, values))
        out[kernel.WHEEL_OUTPUT] = values[len(kernel.OUTPUTS):]
        return out

    def describe(self, state: RunningPantographVehicle) -> str:
        out = self.outputs(state)
        return (f"at rest under a contact force of {state.contact_force_N:.3f} N, working height "
                f"{out['working_height_m']:.4f} m, head at {out['head_height_m']:.6f} m; vehicle "
                f"{'on the track' if state.vehicle is not None else 'off (fixed base)'}")

    def state_from_fields(self, fields: list) -> RunningPantographVehicle:
        """The state back from its serialised fields."""
        values, sizes, *rest = fields
        return RunningPantographVehicle(np.asarray(values, float), tuple(sizes), *rest)
