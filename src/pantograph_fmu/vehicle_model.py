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
from typing import NamedTuple

import numpy as np

from modelkit.errors import ModelError
from modelkit.integrators import GeneralizedAlpha
from modelkit.model import StepMayShrink, StepSizeCache

from .head_roll import ANGLE, RATE, HeadRoll
from .multibody.integrator import ConvergenceError, State, Stepper, scheme_parameters, static_equilibrium
from .multibody.model import ground_load, spring_tensions
from .multibody.pantograph import ELECTROMAGNETIC_INPUTS, LOADED_BODIES, Pantograph, build, static_characteristic
from .track import TabulatedTrack, TrackProfile
from .vehicle import CAR_BODY, Vehicle, VehicleState, at_rest_on, step as vehicle_step

STEPPERS_KEPT = 4
# External loads on the pantograph (the force-table FMUs' outputs), the multibody system's input names:
# x along the pantograph's x axis (from the lower-arm pivot towards the knee), z upwards, at the centre of mass.
EXTERNAL_INPUTS = tuple(f"{body}_{kind}" for body in LOADED_BODIES for kind in ("force_x_N", "force_z_N", "moment_Nm"))
LOAD_INPUTS = (*EXTERNAL_INPUTS, *ELECTROMAGNETIC_INPUTS)
# The head's roll coordinate's inputs (out of the chain's plane).
ROLL_INPUTS = ("lateral_position_m", "head_rolling_moment_Nm")
INPUTS = ("contact_force_N", *EXTERNAL_INPUTS, *ELECTROMAGNETIC_INPUTS, *ROLL_INPUTS)
BODY_ROLL = CAR_BODY + 2
NO_LOAD = np.zeros(4)       # the base load the vehicle sees with vehicle.pantograph_reaction false
WHEELS = 8
RAIL_SLOPE_STEP_M = 1e-3    # central difference of the rail profile (shortest wavelength 3 m: error ~ 1e-7)


class RunningPantographVehicle(NamedTuple):
    """The pantograph's and the vehicle's motion at a time (vehicle None when switched off), and the
    time the run started. A named tuple of values: a step makes a new one."""
    pantograph: State
    vehicle: VehicleState | None
    rail_heights_m: np.ndarray | None   # under each wheel, at time_s (kept for the outputs)
    contact_force_N: float          # the contact force the state was reached under (end of step)
    lateral_position_m: float       # and the contact point's lateral position
    lateral_velocity_m_per_s: float  # its mean rate over the step (the stagger's slope times the speed)
    head_roll: np.ndarray           # the head's roll (head_roll.HeadRoll's state array)
    base_load: np.ndarray           # the pantograph's load on the base (Fx, Fz, M, M_roll) less at_rest_load
                                    # (the car body's over the next step with vehicle.pantograph_reaction)
    at_rest_load: np.ndarray        # that load in the initial state
    time_s: float
    start_time_s: float
    beyond_range_m: float = 0.0     # an initial state under a force outside the working range: see initial_state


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
    """The pantograph (stepper with friction on or off), the vehicle and the track, steppers by step size."""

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
        self._last_vehicle_step = None   # (state stepped from, h, result): a fixed-point iteration repeats it
        self._last_base_motion = None
        # the static force at the ends of the working range, and the stiffness -dF/dW there (level base)
        low, high, dw = p["working_range.lowest_m"], p["working_range.highest_m"], 1e-3
        forces, _ = static_characteristic(pantograph, [low, low + dw, high - dw, high])
        self.range_forces_N = (float(forces[3]), float(forces[0]))              # at the top, at the bottom
        self.range_stiffness_N_per_m = (float(forces[2] - forces[3]) / dw, float(forces[0] - forces[1]) / dw)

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
        last = self._last_base_motion
        if last is not None and last[0] is vehicle:      # a step's and its outputs' (states are values)
            return last[1]
        motion = self.vehicle.base_motion(vehicle.q, vehicle.v)
        self._last_base_motion = (vehicle, motion)
        return motion

    def _pantograph_inputs(self, inputs, force_N: float):
        """The pantograph's input vector under ``force_N``, and the lateral position and rolling moment."""
        *loads, lateral_m, moment_Nm = _finite_values(inputs, (*LOAD_INPUTS, *ROLL_INPUTS))
        u = self._input_template.copy()
        u[self._contact_input] = force_N
        u[self._load_inputs] = loads
        return u, lateral_m, moment_Nm

    def _base_load(self, pantograph: State, u: np.ndarray, pose: np.ndarray, head_roll: np.ndarray) -> np.ndarray:
        """The pantograph's load on its base (Fx, Fz, M about the mounting point, M_roll)."""
        fx, fz, moment = ground_load(self.pantograph.system, pantograph.q, pantograph.acceleration, u,
                                     self.from_outside, pose[:2])
        roll = self.roll
        return np.array([fx, fz, moment, roll.stiffness_Nm_per_rad * head_roll[ANGLE]
                         + roll.damping_Nms_per_rad * head_roll[RATE]])

    def _vehicle_step(self, vehicle: VehicleState, base_load: np.ndarray, t: float, h: float,
                      start_time_s: float):
        """The vehicle one step on under the pantograph's ``base_load`` at the step's start, and the rails
        under its wheels (it does not depend on the step's contact force, so a step repeated from the same
        state, as a fixed-point iteration does, is the last one's: the same numbers)."""
        if not self.reaction_enabled:
            base_load = NO_LOAD
        last = self._last_vehicle_step
        if last is not None and last[0] is vehicle and last[1] == h and np.array_equal(last[2], base_load):
            return last[3]
        scheme = self.schemes.get(h, lambda step: GeneralizedAlpha.named("hht", step, self.hht_alpha))
        rails = self.rail_heights_m(self.position_m(t + h, start_time_s))
        load = self.vehicle.base_load_N(base_load) if self.reaction_enabled else None
        try:
            stepped = vehicle_step(self.vehicle, scheme, vehicle, rails, load)
        except RuntimeError as err:
            raise StepMayShrink(str(err)) from None
        self._last_vehicle_step = (vehicle, h, base_load, (stepped, rails))
        return stepped, rails

    @staticmethod
    def _body_roll(vehicle: VehicleState | None):
        """The car body's roll angle, rate and acceleration (the head support's: the frame is stiff laterally)."""
        if vehicle is None:
            return 0.0, 0.0, 0.0
        return float(vehicle.q[BODY_ROLL]), float(vehicle.v[BODY_ROLL]), float(vehicle.a[BODY_ROLL])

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
        (top_N, bottom_N), (top_k, bottom_k) = self.range_forces_N, self.range_stiffness_N_per_m
        held = min(max(force, top_N), bottom_N)
        beyond_m = (held - force) / (top_k if force < top_N else bottom_k) if held != force else 0.0
        u, lateral_m, moment_Nm = self._pantograph_inputs(inputs, held)
        rails = vehicle = None
        if self.vehicle_enabled:
            x, dx = self.position_m(t, t), RAIL_SLOPE_STEP_M
            rails = self.rail_heights_m(x)
            rate = (self.rail_heights_m(x + dx) - self.rail_heights_m(x - dx)) / (2 * dx) * self.speed_m_per_s
            vehicle = at_rest_on(self.vehicle, rails, time_s=t, rail_velocities_m_per_s=rate)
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
        at_rest_load = self._base_load(state, u, pose, roll)
        return RunningPantographVehicle(state, vehicle, rails, float(force), lateral_m, 0.0, roll, np.zeros(4),
                                        at_rest_load, t, t, float(beyond_m))

    def step(self, state: RunningPantographVehicle, inputs, t: float, h: float) -> RunningPantographVehicle:
        if state.beyond_range_m:
            raise ModelError(f"the pantograph cannot start under a contact force of {state.contact_force_N} N "
                             f"(contact_force_N, initial.contact_force_N): it would stand "
                             f"{abs(state.beyond_range_m):.3f} m {'above' if state.beyond_range_m > 0 else 'below'} "
                             f"its working range (working_range.*)")
        force = _finite(inputs, "contact_force_N")
        u, lateral_m, moment_Nm = self._pantograph_inputs(inputs, force)
        vehicle, rails = (None, None) if state.vehicle is None else \
            self._vehicle_step(state.vehicle, state.base_load, t, h, state.start_time_s)
        pose, velocity = self.base_motion(vehicle)
        try:
            pantograph = self.stepper.step(state.pantograph, h, u, base_pose=pose, base_velocity=velocity)
        except ConvergenceError as err:
            raise StepMayShrink(str(err)) from None
        scheme = self.schemes.get(h, lambda step: GeneralizedAlpha.named("hht", step, self.hht_alpha))
        roll = self.roll.step(scheme, state.head_roll,
                              self.roll.load_Nm(lateral_m, force, moment_Nm, self._body_roll(vehicle)[2]))
        base_load = self._base_load(pantograph, u, pose, roll) - state.at_rest_load
        return RunningPantographVehicle(pantograph, vehicle, rails, float(force), lateral_m,
                                        (lateral_m - state.lateral_position_m) / h, roll, base_load,
                                        state.at_rest_load, state.time_s + h, state.start_time_s)

    def _suspension_force_N(self, q: np.ndarray, v: np.ndarray) -> float:
        """The head suspension's total compression force (both spring-dampers: the planar chain's)."""
        return -float(spring_tensions(self.pantograph.system, q, v, self.suspension).sum())

    def _contact_point(self, q: np.ndarray, v: np.ndarray | None = None):
        """Position (x, z) of the contact strip and its vertical velocity."""
        b = 3 * self.head_body
        angle = q[b + 2]
        c, s = math.cos(angle), math.sin(angle)
        arm_x = c * self.contact_offset[0] - s * self.contact_offset[1]
        arm_z = s * self.contact_offset[0] + c * self.contact_offset[1]
        position = (q[b] + arm_x, q[b + 1] + arm_z)
        return position, (None if v is None else v[b + 1] + v[b + 2] * arm_x)

    def outputs(self, state: RunningPantographVehicle) -> dict:
        m, vehicle = state.pantograph, state.vehicle
        (x, z), dz = self._contact_point(m.q, m.v)
        pose, velocity = self.base_motion(vehicle)
        body_roll, body_roll_rate, _ = self._body_roll(vehicle)
        y, roll = state.lateral_position_m, state.head_roll
        # the strip under the wire: the head rolled on its springs and with the car body (small angles);
        # the rate also has the contact point sliding along the tilted strip
        rise = y * (roll[ANGLE] + body_roll)
        rise_rate = y * (roll[RATE] + body_roll_rate) + state.lateral_velocity_m_per_s * (roll[ANGLE] + body_roll)
        half = 0.5 * self._suspension_force_N(m.q, m.v)
        left, right = self.roll.spring_forces_N(roll)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        if vehicle is None:
            wheel_forces = [self.vehicle.static_wheel_load_N] * WHEELS   # no vehicle dynamics: at rest
        else:
            forces, _ = self.vehicle.contact_forces_N(vehicle.q, state.rail_heights_m)
            wheel_forces = forces.tolist()
        z = z + state.beyond_range_m
        load = state.base_load + state.at_rest_load
        return {"head_height_m": float(z + rise - self.nominal_height_m),
                "head_velocity_m_per_s": float(dz + rise_rate),
                "pantograph_position_m": float(self.position_m(state.time_s, state.start_time_s)),
                "speed_m_per_s": float(self.speed_m_per_s),
                "working_height_m": float(-s * (x - pose[0]) + c * (z - pose[1])),  # (beyond_range_m: vertical)
                "lower_arm_angle_rad": float(m.q[3 * self.lower_arm + 2]),
                "upper_arm_angle_rad": float(m.q[3 * self.upper_arm + 2]),
                "head_pitch_rad": float(m.q[3 * self.head_body + 2]),
                "base_height_m": float(pose[1]), "base_velocity_m_per_s": float(velocity[1]),
                "base_pitch_rad": float(pose[2]), "base_roll_rad": body_roll,
                "head_roll_rad": float(roll[ANGLE]),
                "suspension_force_left_N": half + left, "suspension_force_right_N": half + right,
                "base_vertical_load_N": float(-load[1]), "base_pitching_moment_Nm": float(load[2]),
                "wheel_rail_force_N": wheel_forces}

    def describe(self, state: RunningPantographVehicle) -> str:
        out = self.outputs(state)
        return (f"at rest under a contact force of {state.contact_force_N:.3f} N, working height "
                f"{out['working_height_m']:.4f} m, head at {out['head_height_m']:.6f} m; vehicle "
                f"{'on the track' if state.vehicle is not None else 'off (fixed base)'}")

    def state_from_fields(self, fields: list) -> RunningPantographVehicle:
        """The state back from its serialised fields (dataclasses as dicts)."""
        pantograph, vehicle, *rest = fields
        return RunningPantographVehicle(State(**pantograph), None if vehicle is None else VehicleState(**vehicle),
                                        *rest)
