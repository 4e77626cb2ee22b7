"""The pantograph–vehicle model's step (``vehicle_model``) as one compiled call, and its state as one array.

A step is the vehicle's HHT-α step on the rails at the end of the step (``vehicle._step``, the
rails from the tabulated track, ``track._hermite``), the base's motion from the car body's, the
pantograph's index-3 step on that base (``multibody.kernels.generalized_alpha_step_into``), the
head's roll, the pantograph's load on its base and the outputs. In Python these were a dozen
compiled calls glued by small numpy arrays and dataclasses, and the glue cost more than the
arithmetic: each call unboxes its arguments and boxes its results (≈ 0.05 µs per array), each
dataclass and small array costs about a microsecond. Here the same formulas, in the same order of
operations, run in one call that writes the new state into one flat float array (``Layout``): the
numbers are those of the Python glue, bit for bit (``tests/test_pantograph_vehicle_reference.py``).

A step repeated from the same state with the same step size (what a master's fixed-point iteration
does) takes the vehicle's part and the pantograph's first iteration matrix from the step before
(``reuse``): neither depends on the step's inputs (the vehicle is loaded by the pantograph's load at
the start of the step; the first matrix is built from the start of the step).

The layout: the pantograph's q, q̇, q̈, a, λ, τ (``multibody.integrator.State``), the vehicle's q, q̇,
q̈ and contact load (``vehicle.VehicleState``), the rail heights under the wheels, the head's roll
(``head_roll``), the base load and the one at rest, the contact force, lateral position and its rate
the state was reached with, and the outputs (``OUTPUTS``, then ``wheel_rail_force_N``).

>>> layout = Layout(coordinates=18, constraints=16, joints=7)
>>> layout.size, layout.slice(Q), layout.slice(OUTPUT)
(211, slice(0, 18, None), slice(186, 211, None))
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .head_roll import ANGLE, RATE, roll_load_Nm, roll_step, spring_force_change_N
from .multibody.kernels import _spring, generalized_alpha_step_into, ground_load
from .track import _hermite
from .vehicle import CAR_BODY, COORDINATES, _base_motion, _hertz_at, _load_on_car_body, _step as vehicle_step

# the parts of the state array, in order (``Layout``)
(Q, V, ACC, ALG, LAM, TAU, VEHICLE_Q, VEHICLE_V, VEHICLE_A, VEHICLE_LOAD, RAILS, ROLL, BASE_LOAD, AT_REST_LOAD,
 FORCE, LATERAL, LATERAL_RATE, OUTPUT, PARTS) = range(19)
WHEELS = 8
# the outputs in the state's OUTPUT part, then the eight wheel-rail forces
OUTPUTS = ("head_height_m", "head_velocity_m_per_s", "pantograph_position_m", "speed_m_per_s", "working_height_m",
           "lower_arm_angle_rad", "upper_arm_angle_rad", "head_pitch_rad", "base_height_m", "base_velocity_m_per_s",
           "base_pitch_rad", "base_roll_rad", "head_roll_rad", "suspension_force_left_N", "suspension_force_right_N",
           "base_vertical_load_N", "base_pitching_moment_Nm")
WHEEL_OUTPUT = "wheel_rail_force_N"
(HEAD_HEIGHT, HEAD_VELOCITY, POSITION, SPEED, WORKING_HEIGHT, LOWER_ARM_ANGLE, UPPER_ARM_ANGLE, HEAD_PITCH,
 BASE_HEIGHT, BASE_VELOCITY, BASE_PITCH, BASE_ROLL, HEAD_ROLL, SUSPENSION_LEFT, SUSPENSION_RIGHT, BASE_VERTICAL_LOAD,
 BASE_PITCHING_MOMENT) = range(len(OUTPUTS))
BODY_ROLL = CAR_BODY + 2
# the model's constants (one float array, ``PantographVehicleModel.constants``)
(SPEED_M_PER_S, START_POSITION_M, WHEELSET_AHEAD_M, STATIC_DEFLECTION_M, HERTZ_G, STATIC_WHEEL_LOAD_N,
 ROOF_HEIGHT_M, KNEE_SIGN, ROLL_INERTIA, ROLL_STIFFNESS, ROLL_DAMPING, ROLL_HALF_SPACING_M, NOMINAL_HEIGHT_M,
 CONTACT_X_M, CONTACT_Z_M, CREEP, TOLERANCE_M, VEHICLE_TOLERANCE_M, TABLE_SPACING_M, CONSTANTS) = range(20)
# and its integer settings (``PantographVehicleModel.settings``)
(HEAD_BODY, LOWER_ARM, UPPER_ARM, CONTACT_INPUT, VEHICLE_ON, REACTION_ON, MAX_ITERATIONS, VEHICLE_MAX_ITERATIONS,
 SETTINGS) = range(9)
# what a step returns besides 0 (done) and the index + 1 of an input that is not a finite number
VEHICLE_FAILED, PANTOGRAPH_FAILED, TRACK_NOT_COVERED = -1, -2, -3
NEW_STATE_ARGUMENT = 12     # model_step's argument x, the new state


class Layout:
    """Where each part lies in the state array, for a pantograph of the given sizes."""

    def __init__(self, coordinates: int, constraints: int, joints: int):
        sizes = [0] * PARTS
        sizes[Q] = sizes[V] = sizes[ACC] = sizes[ALG] = coordinates
        sizes[LAM], sizes[TAU] = constraints, joints
        sizes[VEHICLE_Q] = sizes[VEHICLE_V] = sizes[VEHICLE_A] = sizes[VEHICLE_LOAD] = COORDINATES
        sizes[RAILS] = WHEELS
        sizes[ROLL] = sizes[BASE_LOAD] = sizes[AT_REST_LOAD] = 4
        sizes[FORCE] = sizes[LATERAL] = sizes[LATERAL_RATE] = 1
        sizes[OUTPUT] = len(OUTPUTS) + WHEELS
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)   # part k: offsets[k:k + 2]
        self.size = int(self.offsets[-1])

    def slice(self, part: int) -> slice:
        return slice(int(self.offsets[part]), int(self.offsets[part + 1]))


@njit(cache=True, inline="always")
def _part(x, offsets, part):
    return x[offsets[part]:offsets[part + 1]]


@njit(cache=True, boundscheck=False)
def contact_point(q, v, head_body, offset_x, offset_z):
    """(x, z) of the contact strip and its vertical velocity (``PantographVehicleModel._contact_point``)."""
    b = 3 * head_body
    c, s = np.cos(q[b + 2]), np.sin(q[b + 2])
    arm_x = c * offset_x - s * offset_z
    arm_z = s * offset_x + c * offset_z
    return q[b] + arm_x, q[b + 1] + arm_z, v[b + 1] + v[b + 2] * arm_x


@njit(cache=True, boundscheck=False)
def base_load(q, acc, inputs, from_outside, pose, roll, roll_stiffness, roll_damping, mass, gravity, force_body,
              force_s, force_dir, torque_a, torque_b, out):
    """The pantograph's load on its base into ``out``: (Fx, Fz, M about the mounting point) by the balance of
    momentum (``multibody.kernels.ground_load``), and the head springs' rolling moment M_roll."""
    fx, fz, moment = ground_load(q, acc, mass, gravity, inputs, from_outside, force_body, force_s, force_dir, torque_a,
                                 torque_b, pose[:2])
    out[0], out[1], out[2] = fx, fz, moment
    out[3] = roll_stiffness * roll[ANGLE] + roll_damping * roll[RATE]


@njit(cache=True, boundscheck=False)
def fill_outputs(x, offsets, constants, settings, time_s, start_time_s, beyond_range_m, pose, velocity, vehicle_rows,
                 spring_a, spring_b, spring_sa, spring_sb, spring_k, spring_c, spring_free, suspension):
    """The outputs of the state in ``x`` (its base at ``pose``, ``velocity``) into its OUTPUT part."""
    q, v, roll, out = _part(x, offsets, Q), _part(x, offsets, V), _part(x, offsets, ROLL), _part(x, offsets, OUTPUT)
    strip_x, strip_z, strip_rate = contact_point(q, v, settings[HEAD_BODY], constants[CONTACT_X_M],
                                                 constants[CONTACT_Z_M])
    vehicle_on = settings[VEHICLE_ON] != 0
    body_roll = _part(x, offsets, VEHICLE_Q)[BODY_ROLL] if vehicle_on else 0.0
    body_roll_rate = _part(x, offsets, VEHICLE_V)[BODY_ROLL] if vehicle_on else 0.0
    y = x[offsets[LATERAL]]
    # the strip under the wire: the head rolled on its springs and with the car body (small angles);
    # the rate also has the contact point sliding along the tilted strip
    rise = y * (roll[ANGLE] + body_roll)
    rise_rate = y * (roll[RATE] + body_roll_rate) + x[offsets[LATERAL_RATE]] * (roll[ANGLE] + body_roll)
    # the head suspension's compression force, both spring-dampers (between two bodies: no base)
    nb, at_rest = q.shape[0] // 3, np.zeros(3)
    tensions = 0.0
    for k in range(suspension.shape[0]):
        tensions += _spring(q, v, nb, at_rest, at_rest, suspension[k], spring_a, spring_b, spring_sa, spring_sb,
                            spring_k, spring_c, spring_free)[0]
    half = 0.5 * -tensions
    change = spring_force_change_N(constants[ROLL_STIFFNESS], constants[ROLL_DAMPING], constants[ROLL_HALF_SPACING_M],
                                   roll)
    cos_pitch, sin_pitch = np.cos(pose[2]), np.sin(pose[2])
    wheels = out[len(OUTPUTS):]
    if vehicle_on:
        stiffness = np.empty(WHEELS)
        _hertz_at(vehicle_rows, _part(x, offsets, VEHICLE_Q), _part(x, offsets, RAILS),
                  constants[STATIC_DEFLECTION_M], constants[HERTZ_G], wheels, stiffness)
    else:                                          # no vehicle dynamics: at rest
        wheels[:] = constants[STATIC_WHEEL_LOAD_N]
    strip_z = strip_z + beyond_range_m
    load = _part(x, offsets, BASE_LOAD) + _part(x, offsets, AT_REST_LOAD)
    out[HEAD_HEIGHT] = strip_z + rise - constants[NOMINAL_HEIGHT_M]
    out[HEAD_VELOCITY] = strip_rate + rise_rate
    out[POSITION] = constants[START_POSITION_M] + constants[SPEED_M_PER_S] * (time_s - start_time_s)
    out[SPEED] = constants[SPEED_M_PER_S]
    out[WORKING_HEIGHT] = -sin_pitch * (strip_x - pose[0]) + cos_pitch * (strip_z - pose[1])  # beyond: vertical
    out[LOWER_ARM_ANGLE] = q[3 * settings[LOWER_ARM] + 2]
    out[UPPER_ARM_ANGLE] = q[3 * settings[UPPER_ARM] + 2]
    out[HEAD_PITCH] = q[3 * settings[HEAD_BODY] + 2]
    out[BASE_HEIGHT], out[BASE_VELOCITY], out[BASE_PITCH], out[BASE_ROLL] = pose[1], velocity[1], pose[2], body_roll
    out[HEAD_ROLL] = roll[ANGLE]
    out[SUSPENSION_LEFT], out[SUSPENSION_RIGHT] = half + -change, half + change
    out[BASE_VERTICAL_LOAD], out[BASE_PITCHING_MOMENT] = -load[1], load[2]


@njit(cache=True, boundscheck=False)
def model_step(start, inputs, t, h, scheme_h, scheme_alpha_m, scheme_alpha_f, scheme_beta, scheme_gamma,
               pantograph_scheme, time_s, start_time_s, x, previous, reuse, offsets, constants, settings,
               u_template, load_inputs, from_outside, suspension, vehicle_mass, vehicle_damping, vehicle_stiffness,
               vehicle_rows, roof_row, wheel_rail, wheel_of_wheelset, wheelset_behind_m, table_heights, table_slopes,
               table_first_node, first_lu, first_perm, first_sticking, mass, gravity, rev_a, rev_b, rev_sa, rev_sb,
               pri_a, pri_b, pri_sa, pri_sb, pri_normal, pri_angle, drv_body, drv_s, drv_dir, spring_a, spring_b,
               spring_sa, spring_sb, spring_k, spring_c, spring_free, torsion_a, torsion_b, torsion_k, torsion_c,
               torsion_free, force_body, force_s, force_dir, torque_a, torque_b, friction_joints, friction_Nm,
               friction_m):
    """One step of ``vehicle_model.PantographVehicleModel`` from the state ``start`` into ``x`` (the same
    layout) under ``inputs`` (``vehicle_model.INPUTS``, end of step). ``scheme_*``: the vehicle's and the
    roll's HHT-α (``modelkit.integrators.GeneralizedAlpha``), ``pantograph_scheme`` (α_m, α_f, β, γ) the
    pantograph's; ``previous``: the state a step from ``start`` with this ``t`` and ``h`` made, whose
    vehicle part and first iteration matrix (``first_*``) are taken with ``reuse``. Returns 0, or the index
    + 1 of the first input that is not a finite number, or VEHICLE_FAILED, PANTOGRAPH_FAILED,
    TRACK_NOT_COVERED."""
    for i in range(inputs.shape[0]):
        if not np.isfinite(inputs[i]):
            return i + 1
    force, lateral_m, moment_Nm = inputs[0], inputs[inputs.shape[0] - 2], inputs[inputs.shape[0] - 1]
    u = u_template.copy()
    u[settings[CONTACT_INPUT]] = force
    for j in range(load_inputs.shape[0]):
        u[load_inputs[j]] = inputs[1 + j]
    pose, velocity = np.zeros(3), np.zeros(3)
    vehicle_on = settings[VEHICLE_ON] != 0
    if vehicle_on:
        parts = (VEHICLE_Q, VEHICLE_V, VEHICLE_A, VEHICLE_LOAD, RAILS)
        if reuse:
            for part in parts:
                _part(x, offsets, part)[:] = _part(previous, offsets, part)
        else:
            # the rails under the wheels at the end of the step (``PantographVehicleModel.rail_heights_m``)
            position = constants[START_POSITION_M] + constants[SPEED_M_PER_S] * ((t + h) - start_time_s)
            wheelsets = np.empty(wheelset_behind_m.shape[0])
            for k in range(wheelsets.shape[0]):
                wheelsets[k] = position + constants[WHEELSET_AHEAD_M] - wheelset_behind_m[k]
            heights, covered = _hermite(table_heights, table_slopes, table_first_node, constants[TABLE_SPACING_M],
                                        wheelsets)
            if not covered:
                return TRACK_NOT_COVERED
            rails = _part(x, offsets, RAILS)
            for w in range(WHEELS):
                rails[w] = heights[wheel_rail[w], wheel_of_wheelset[w]]
            # the pantograph's load at the start of the step on the car body (``Vehicle.base_load_N``)
            external = np.zeros(COORDINATES)
            if settings[REACTION_ON] != 0:
                _load_on_car_body(_part(start, offsets, BASE_LOAD), roof_row, constants[ROOF_HEIGHT_M],
                                  constants[KNEE_SIGN], external)
            vq, vv, va, vload, iterations = vehicle_step(
                vehicle_mass, vehicle_damping, vehicle_stiffness, vehicle_rows, _part(start, offsets, VEHICLE_Q),
                _part(start, offsets, VEHICLE_V), _part(start, offsets, VEHICLE_A),
                _part(start, offsets, VEHICLE_LOAD), external, rails, scheme_alpha_m, scheme_alpha_f, scheme_beta,
                scheme_gamma, scheme_h, constants[STATIC_DEFLECTION_M], constants[HERTZ_G],
                constants[STATIC_WHEEL_LOAD_N], constants[VEHICLE_TOLERANCE_M], settings[VEHICLE_MAX_ITERATIONS])
            if iterations < 0:
                return VEHICLE_FAILED
            _part(x, offsets, VEHICLE_Q)[:] = vq
            _part(x, offsets, VEHICLE_V)[:] = vv
            _part(x, offsets, VEHICLE_A)[:] = va
            _part(x, offsets, VEHICLE_LOAD)[:] = vload
        _base_motion(_part(x, offsets, VEHICLE_Q), _part(x, offsets, VEHICLE_V), roof_row, constants[ROOF_HEIGHT_M],
                     constants[KNEE_SIGN], pose, velocity)
    else:
        for part in (VEHICLE_Q, VEHICLE_V, VEHICLE_A, VEHICLE_LOAD, RAILS):
            _part(x, offsets, part)[:] = 0.0
    q1, v1, acc1 = _part(x, offsets, Q), _part(x, offsets, V), _part(x, offsets, ACC)
    tau0 = _part(start, offsets, TAU)[friction_joints]
    tau1 = np.empty(friction_joints.shape[0])
    iterations = generalized_alpha_step_into(
        _part(start, offsets, Q), _part(start, offsets, V), _part(start, offsets, ACC), _part(start, offsets, ALG),
        _part(start, offsets, LAM), tau0, h, pantograph_scheme[0], pantograph_scheme[1], pantograph_scheme[2],
        pantograph_scheme[3], u, np.zeros(0), pose, velocity, mass, gravity, rev_a, rev_b, rev_sa, rev_sb, pri_a,
        pri_b, pri_sa, pri_sb, pri_normal, pri_angle, drv_body, drv_s, drv_dir, spring_a, spring_b, spring_sa,
        spring_sb, spring_k, spring_c, spring_free, torsion_a, torsion_b, torsion_k, torsion_c, torsion_free,
        force_body, force_s, force_dir, torque_a, torque_b, friction_joints, friction_Nm, friction_m,
        constants[CREEP], constants[TOLERANCE_M], settings[MAX_ITERATIONS], q1, v1, acc1, _part(x, offsets, ALG),
        _part(x, offsets, LAM), tau1, first_lu, first_perm, first_sticking, reuse)
    if iterations < 0:
        return PANTOGRAPH_FAILED
    torques = _part(x, offsets, TAU)
    torques[:] = 0.0
    torques[friction_joints] = tau1
    # the head's roll
    body_roll_acceleration = _part(x, offsets, VEHICLE_A)[BODY_ROLL] if vehicle_on else 0.0
    damping, stiffness = constants[ROLL_DAMPING], constants[ROLL_STIFFNESS]
    roll = _part(x, offsets, ROLL)
    roll_step(constants[ROLL_INERTIA], damping, stiffness, scheme_h, scheme_alpha_m, scheme_alpha_f, scheme_beta,
              scheme_gamma, _part(start, offsets, ROLL),
              roll_load_Nm(constants[ROLL_INERTIA], lateral_m, force, moment_Nm, body_roll_acceleration), roll)
    # the pantograph's load on its base, less the one at rest
    at_rest, load = _part(start, offsets, AT_REST_LOAD), _part(x, offsets, BASE_LOAD)
    base_load(q1, acc1, u, from_outside, pose, roll, stiffness, damping, mass, gravity, force_body, force_s, force_dir,
              torque_a, torque_b, load)
    for k in range(4):
        load[k] -= at_rest[k]
    _part(x, offsets, AT_REST_LOAD)[:] = at_rest
    x[offsets[FORCE]], x[offsets[LATERAL]] = force, lateral_m
    x[offsets[LATERAL_RATE]] = (lateral_m - start[offsets[LATERAL]]) / h
    fill_outputs(x, offsets, constants, settings, time_s, start_time_s, 0.0, pose, velocity, vehicle_rows, spring_a,
                 spring_b, spring_sa, spring_sb, spring_k, spring_c, spring_free, suspension)
    return 0
