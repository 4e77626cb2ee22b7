"""Planar multibody systems as data: bodies, joints, force elements and inputs.

Absolute coordinates: body ``b`` has ``q[3b:3b+3] = (x_m, z_m, theta_rad)``, the
position of its centre of mass (x longitudinal, z upwards) and its angle. A point
with body-fixed offset ``s`` from the centre of mass is at ``r + A(theta) s``. The
ground (the base) is an extra body after the last one, at (0, 0, 0) in the
reference configuration, where its points are given in global coordinates; its
pose and velocity may be given per step (a moving base: the vehicle's roof).

Everything is described in one reference configuration: a body by its centre of
mass and angle there, a joint or a force element by the global position of its
point(s) there. :func:`compile_system` turns that description into the arrays the
integrator works on (:class:`System`).

>>> pendulum = compile_system(
...     [Body("rod", mass_kg=2.0, inertia_kgm2=2.0 / 12, centre_m=(0.5, 0.0))],
...     [RevoluteJoint("pivot", None, "rod", point_m=(0.0, 0.0))])
>>> pendulum.coordinate_count, pendulum.constraint_count
(3, 2)
>>> bool(abs(constraint_residual(pendulum, pendulum.reference_q)).max() < 1e-15)
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pantograph_fmu.multibody import kernels

GRAVITY_M_PER_S2 = 9.80665


@dataclass(frozen=True)
class Body:
    """A rigid body: mass, inertia about its centre of mass, pose in the reference configuration."""

    name: str
    mass_kg: float
    inertia_kgm2: float
    centre_m: tuple[float, float]
    angle_rad: float = 0.0


@dataclass(frozen=True)
class RevoluteJoint:
    """A pin between ``body_a`` and ``body_b`` (None: the ground) at ``point_m`` (reference configuration).

    Dry friction: a torque of at most ``friction_torque_Nm`` plus
    ``friction_coefficient * pin_radius_m`` times the magnitude of the joint's reaction force.
    """

    name: str
    body_a: str | None
    body_b: str
    point_m: tuple[float, float]
    friction_torque_Nm: float = 0.0
    friction_coefficient: float = 0.0
    pin_radius_m: float = 0.0


@dataclass(frozen=True)
class PrismaticJoint:
    """``body_b`` slides on ``body_a`` along ``axis`` (global, reference configuration) through ``point_m``.

    No relative rotation; the point of ``body_b`` at ``point_m`` stays on the line
    through the point of ``body_a`` at ``point_m`` along ``axis``.
    """

    name: str
    body_a: str | None
    body_b: str
    point_m: tuple[float, float]
    axis: tuple[float, float]


@dataclass(frozen=True)
class SpringDamper:
    """A linear spring and damper between a point of ``body_a`` and a point of ``body_b``.

    Force along the line of the points, tension positive:
    ``stiffness * (length - free_length) + damping * d(length)/dt``. The free length
    defaults to the distance in the reference configuration.
    """

    name: str
    body_a: str | None
    point_a_m: tuple[float, float]
    body_b: str | None
    point_b_m: tuple[float, float]
    stiffness_N_per_m: float
    damping_Ns_per_m: float = 0.0
    free_length_m: float | None = None


@dataclass(frozen=True)
class TorsionSpring:
    """A torque ``−stiffness (ψ − free_angle) − damping ψ̇`` on ``body_b`` (reaction on ``body_a``),
    ψ = θ_b − θ_a the relative angle (a rotational spring-damper, or a drive's torque slope)."""

    name: str
    body_a: str | None
    body_b: str
    stiffness_Nm_per_rad: float
    free_angle_rad: float
    damping_Nms_per_rad: float = 0.0


@dataclass(frozen=True)
class PointForce:
    """An input: a force of the given value along the global ``direction`` at a point of ``body``."""

    name: str
    body: str
    point_m: tuple[float, float]
    direction: tuple[float, float]


@dataclass(frozen=True)
class Torque:
    """An input: a torque of the given value on ``body_b`` and its reaction on ``body_a`` (None: ground)."""

    name: str
    body_a: str | None
    body_b: str


@dataclass(frozen=True)
class PointDriver:
    """A rheonomic constraint: the coordinate along ``direction`` of a point of ``body`` equals a target.

    The target is given per step (or per static solve); the multiplier is the force
    with which the driver pushes the point against ``direction`` (a driver along +z
    on the collector head is a rigid contact wire, its multiplier the contact force).
    """

    name: str
    body: str
    point_m: tuple[float, float]
    direction: tuple[float, float] = (0.0, 1.0)


@dataclass(frozen=True)
class System:
    """The arrays of a compiled planar multibody system (see :func:`compile_system`)."""

    body_names: tuple[str, ...]
    mass_diagonal: np.ndarray            # (3 nb,): m, m, J per body
    gravity_force: np.ndarray            # (3 nb,) generalized gravity force
    reference_q: np.ndarray              # (3 nb,)
    # revolute joints: body indices (nb = ground) and body-fixed offsets
    rev_names: tuple[str, ...]
    rev_a: np.ndarray
    rev_b: np.ndarray
    rev_sa: np.ndarray                   # (nr, 2)
    rev_sb: np.ndarray
    rev_friction_Nm: np.ndarray          # (nr,) reaction-independent friction torque
    rev_friction_m: np.ndarray           # (nr,) coefficient times pin radius
    # prismatic joints
    pri_names: tuple[str, ...]
    pri_a: np.ndarray
    pri_b: np.ndarray
    pri_sa: np.ndarray
    pri_sb: np.ndarray
    pri_normal: np.ndarray               # (np, 2) normal to the axis, fixed in body a
    pri_angle_rad: np.ndarray            # (np,) reference relative angle theta_b - theta_a
    # point drivers
    driver_names: tuple[str, ...]
    driver_body: np.ndarray
    driver_s: np.ndarray
    driver_dir: np.ndarray
    # spring-dampers
    spring_names: tuple[str, ...]
    spring_a: np.ndarray
    spring_b: np.ndarray
    spring_sa: np.ndarray
    spring_sb: np.ndarray
    spring_k: np.ndarray
    spring_c: np.ndarray
    spring_free_m: np.ndarray
    # torsion springs
    torsion_names: tuple[str, ...]
    torsion_a: np.ndarray
    torsion_b: np.ndarray
    torsion_k: np.ndarray
    torsion_c: np.ndarray
    torsion_free_rad: np.ndarray
    # inputs: point forces then torques, in the order given
    input_names: tuple[str, ...]
    force_body: np.ndarray
    force_s: np.ndarray
    force_dir: np.ndarray
    torque_a: np.ndarray
    torque_b: np.ndarray

    @property
    def body_count(self) -> int:
        return len(self.body_names)

    @property
    def coordinate_count(self) -> int:
        return 3 * self.body_count

    @property
    def constraint_count(self) -> int:
        return 2 * len(self.rev_names) + 2 * len(self.pri_names) + len(self.driver_names)

    @property
    def friction_count(self) -> int:
        return len(self.rev_names)

    def body(self, name: str) -> int:
        """Index of the body called ``name``."""
        try:
            return self.body_names.index(name)
        except ValueError:
            raise KeyError(f"no body named '{name}' (bodies: {', '.join(self.body_names)})") from None

    def input_index(self, name: str) -> int:
        try:
            return self.input_names.index(name)
        except ValueError:
            raise KeyError(f"no input named '{name}' (inputs: {', '.join(self.input_names)})") from None


def rotate(angle_rad: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``A(angle) s`` row by row: (k,) angles, (k, 2) vectors.

    >>> rotate(np.array([np.pi / 2]), np.array([[1.0, 0.0]])).round(12).tolist()
    [[0.0, 1.0]]
    """
    c, s_ = np.cos(angle_rad), np.sin(angle_rad)
    return np.stack([c * s[:, 0] - s_ * s[:, 1], s_ * s[:, 0] + c * s[:, 1]], axis=1)


def perpendicular(g: np.ndarray) -> np.ndarray:
    """The rotation by +90° of each row: d(A s)/d(theta) = perpendicular(A s)."""
    return np.stack([-g[:, 1], g[:, 0]], axis=1)


def _check_positive(owner: str, name: str, value: float) -> None:
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{owner}: {name} must be positive (got {value})")


def _check_non_negative(owner: str, name: str, value: float) -> None:
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"{owner}: {name} must not be negative (got {value})")


def compile_system(bodies, joints, springs=(), inputs=()) -> System:
    """Check a description and turn it into a :class:`System`.

    ``springs`` holds :class:`SpringDamper` and :class:`TorsionSpring`.
    ``joints`` holds :class:`RevoluteJoint`, :class:`PrismaticJoint` and
    :class:`PointDriver`; ``inputs``
    holds :class:`PointForce` and :class:`Torque` (their values are given per step).
    """
    names = tuple(b.name for b in bodies)
    if len(set(names)) != len(names):
        raise ValueError(f"body names must be unique (got {', '.join(names)})")
    for b in bodies:
        _check_positive(f"body '{b.name}'", "mass_kg", b.mass_kg)
        _check_positive(f"body '{b.name}'", "inertia_kgm2", b.inertia_kgm2)
    nb = len(bodies)
    ref_q = np.array([[*b.centre_m, b.angle_rad] for b in bodies], dtype=float).reshape(-1)
    ref_all = np.concatenate([ref_q, np.zeros(3)])

    def index(owner: str, name: str | None) -> int:
        if name is None:
            return nb
        if name not in names:
            raise ValueError(f"{owner}: unknown body '{name}' (bodies: {', '.join(names)})")
        return names.index(name)

    def offset(i: int, point) -> np.ndarray:
        """Body-fixed offset of the global reference point ``point`` on body ``i``."""
        r, th = ref_all[3 * i:3 * i + 2], ref_all[3 * i + 2]
        return rotate(np.array([-th]), (np.asarray(point, float) - r)[None, :])[0]

    revs = [j for j in joints if isinstance(j, RevoluteJoint)]
    pris = [j for j in joints if isinstance(j, PrismaticJoint)]
    drivers = [j for j in joints if isinstance(j, PointDriver)]
    db = np.array([index(f"driver '{d.name}'", d.body) for d in drivers], dtype=int)
    for j in revs:
        for attr in ("friction_torque_Nm", "friction_coefficient", "pin_radius_m"):
            _check_non_negative(f"joint '{j.name}'", attr, getattr(j, attr))
    ra = np.array([index(f"joint '{j.name}'", j.body_a) for j in revs], dtype=int)
    rb = np.array([index(f"joint '{j.name}'", j.body_b) for j in revs], dtype=int)
    pa = np.array([index(f"joint '{j.name}'", j.body_a) for j in pris], dtype=int)
    pb = np.array([index(f"joint '{j.name}'", j.body_b) for j in pris], dtype=int)
    normals = []
    for j, i in zip(pris, pa):
        axis = np.asarray(j.axis, float)
        if not np.linalg.norm(axis) > 0:
            raise ValueError(f"joint '{j.name}': axis must not be zero")
        normals.append(offset(i, ref_all[3 * i:3 * i + 2] + perpendicular(axis[None, :] / np.linalg.norm(axis))[0]))
    torsions = [s for s in springs if isinstance(s, TorsionSpring)]
    springs = [s for s in springs if isinstance(s, SpringDamper)]
    for s in torsions:
        _check_non_negative(f"torsion spring '{s.name}'", "damping_Nms_per_rad", s.damping_Nms_per_rad)
        if not np.isfinite(s.stiffness_Nm_per_rad):
            raise ValueError(f"torsion spring '{s.name}': stiffness_Nm_per_rad must be finite")
    sa = np.array([index(f"spring '{s.name}'", s.body_a) for s in springs], dtype=int)
    sb = np.array([index(f"spring '{s.name}'", s.body_b) for s in springs], dtype=int)
    free = []
    for s in springs:
        _check_non_negative(f"spring '{s.name}'", "stiffness_N_per_m", s.stiffness_N_per_m)
        _check_non_negative(f"spring '{s.name}'", "damping_Ns_per_m", s.damping_Ns_per_m)
        length = float(np.linalg.norm(np.subtract(s.point_b_m, s.point_a_m)))
        free.append(length if s.free_length_m is None else s.free_length_m)
        if length == 0.0:
            raise ValueError(f"spring '{s.name}': its two points coincide (the line of action is undefined)")
    forces = [u for u in inputs if isinstance(u, PointForce)]
    torques = [u for u in inputs if isinstance(u, Torque)]
    for item in forces + drivers:
        if item.body is None:
            raise ValueError(f"'{item.name}': a point force or driver needs a body, not the ground")
    fb = np.array([index(f"input '{u.name}'", u.body) for u in forces], dtype=int)
    ta = np.array([index(f"input '{u.name}'", u.body_a) for u in torques], dtype=int)
    tb = np.array([index(f"input '{u.name}'", u.body_b) for u in torques], dtype=int)
    mass = np.array([[b.mass_kg, b.mass_kg, b.inertia_kgm2] for b in bodies], dtype=float).reshape(-1)
    gravity = np.zeros(3 * nb)
    gravity[1::3] = -GRAVITY_M_PER_S2 * mass[0::3]

    def pairs(items, a, b, attr_a, attr_b):
        return (np.array([offset(i, getattr(x, attr_a)) for x, i in zip(items, a)]).reshape(-1, 2),
                np.array([offset(i, getattr(x, attr_b)) for x, i in zip(items, b)]).reshape(-1, 2))

    rsa, rsb = pairs(revs, ra, rb, "point_m", "point_m")
    psa, psb = pairs(pris, pa, pb, "point_m", "point_m")
    ssa, ssb = pairs(springs, sa, sb, "point_a_m", "point_b_m")
    return System(
        body_names=names, mass_diagonal=mass, gravity_force=gravity, reference_q=ref_q,
        rev_names=tuple(j.name for j in revs), rev_a=ra, rev_b=rb, rev_sa=rsa, rev_sb=rsb,
        rev_friction_Nm=np.array([j.friction_torque_Nm for j in revs], dtype=float),
        rev_friction_m=np.array([j.friction_coefficient * j.pin_radius_m for j in revs], dtype=float),
        pri_names=tuple(j.name for j in pris), pri_a=pa, pri_b=pb, pri_sa=psa, pri_sb=psb,
        pri_normal=np.array(normals, dtype=float).reshape(-1, 2),
        pri_angle_rad=np.array([ref_all[3 * b + 2] - ref_all[3 * a + 2] for a, b in zip(pa, pb)], dtype=float),
        driver_names=tuple(d.name for d in drivers), driver_body=db,
        driver_s=np.array([offset(i, d.point_m) for d, i in zip(drivers, db)]).reshape(-1, 2),
        driver_dir=np.array([np.asarray(d.direction, float) / np.linalg.norm(d.direction) for d in drivers]
                            ).reshape(-1, 2),
        spring_names=tuple(s.name for s in springs), spring_a=sa, spring_b=sb, spring_sa=ssa, spring_sb=ssb,
        spring_k=np.array([s.stiffness_N_per_m for s in springs], dtype=float),
        spring_c=np.array([s.damping_Ns_per_m for s in springs], dtype=float),
        spring_free_m=np.array(free, dtype=float),
        torsion_names=tuple(s.name for s in torsions),
        torsion_a=np.array([index(f"torsion spring '{s.name}'", s.body_a) for s in torsions], dtype=int),
        torsion_b=np.array([index(f"torsion spring '{s.name}'", s.body_b) for s in torsions], dtype=int),
        torsion_k=np.array([s.stiffness_Nm_per_rad for s in torsions], dtype=float),
        torsion_c=np.array([s.damping_Nms_per_rad for s in torsions], dtype=float),
        torsion_free_rad=np.array([s.free_angle_rad for s in torsions], dtype=float),
        input_names=tuple(u.name for u in forces) + tuple(u.name for u in torques),
        force_body=fb, force_s=np.array([offset(i, u.point_m) for u, i in zip(forces, fb)]).reshape(-1, 2),
        force_dir=np.array([np.asarray(u.direction, float) / np.linalg.norm(u.direction) for u in forces]
                           ).reshape(-1, 2),
        torque_a=ta, torque_b=tb)


def extended(system: System, q: np.ndarray) -> np.ndarray:
    """The coordinates with the ground's (0, 0, 0) appended, as a (nb + 1, 3) array."""
    return np.concatenate([q, np.zeros(3)]).reshape(-1, 3)


def point_positions(system: System, q: np.ndarray, bodies: np.ndarray, offsets: np.ndarray):
    """Global positions (k, 2) of body-fixed points and their arms ``A s`` (k, 2)."""
    qe = extended(system, q)
    arms = rotate(qe[bodies, 2], offsets)
    return qe[bodies, :2] + arms, arms


def _base(pose) -> np.ndarray:
    pose = np.zeros(3) if pose is None else np.asarray(pose, float)
    if pose.shape != (3,):
        raise ValueError(f"a base pose or velocity is (x, z, theta), got shape {pose.shape}")
    return pose


def _constraint_terms(system: System, q, multipliers, targets, base_pose=None):
    s = system
    return kernels.constraint_terms(np.asarray(q, float), _base(base_pose), np.asarray(multipliers, float),
                                    _targets(system, targets), s.rev_a, s.rev_b, s.rev_sa, s.rev_sb, s.pri_a,
                                    s.pri_b, s.pri_sa, s.pri_sb, s.pri_normal, s.pri_angle_rad, s.driver_body,
                                    s.driver_s, s.driver_dir)


def _targets(system: System, targets) -> np.ndarray:
    targets = np.zeros(len(system.driver_names)) if targets is None else np.asarray(targets, float)
    if len(targets) != len(system.driver_names):
        raise ValueError(f"expected {len(system.driver_names)} driver targets, got {len(targets)}")
    return targets


def constraint_residual(system: System, q: np.ndarray, targets: np.ndarray | None = None,
                        base_pose: np.ndarray | None = None) -> np.ndarray:
    """Φ(q): per revolute joint the gap between its two points (x, z) [m]; per prismatic
    joint the relative rotation [rad] and the offset across the axis [m]; per driver
    the point's coordinate minus its target [m] (``targets``). ``base_pose``: the
    ground's (x, z, θ), default (0, 0, 0)."""
    return _constraint_terms(system, q, np.zeros(system.constraint_count), targets, base_pose)[0]


def constraint_jacobian(system: System, q: np.ndarray, base_pose: np.ndarray | None = None,
                        with_base: bool = False) -> np.ndarray:
    """Φ_q(q), (constraint_count, coordinate_count); ``with_base`` adds the three columns of the base's pose."""
    jac = _constraint_terms(system, q, np.zeros(system.constraint_count), None, base_pose)[1]
    return jac if with_base else jac[:, :system.coordinate_count]


def constraint_hessian_diagonal(system: System, q: np.ndarray, multipliers: np.ndarray,
                                base_pose: np.ndarray | None = None) -> np.ndarray:
    """The angle–angle terms of d(Φ_qᵀ λ)/dq of the revolute joints and drivers (a diagonal).

    The prismatic joints' second derivatives are left out: Newton iterations
    converge to the same solution without them (they only change the rate).
    """
    return _constraint_terms(system, q, multipliers, None, base_pose)[2][:system.coordinate_count]


def _force_terms(system: System, q, v, inputs, base_pose=None, base_velocity=None):
    s = system
    if len(inputs) != len(s.input_names):
        raise ValueError(f"expected {len(s.input_names)} input values ({', '.join(s.input_names)}), "
                         f"got {len(inputs)}")
    return kernels.force_terms(np.asarray(q, float), np.asarray(v, float), _base(base_pose), _base(base_velocity),
                               np.asarray(inputs, float),
                               s.gravity_force, s.spring_a, s.spring_b, s.spring_sa, s.spring_sb, s.spring_k,
                               s.spring_c, s.spring_free_m, s.torsion_a, s.torsion_b, s.torsion_k, s.torsion_c,
                               s.torsion_free_rad, s.force_body, s.force_s, s.force_dir, s.torque_a, s.torque_b)


def applied_force(system: System, q: np.ndarray, v: np.ndarray, inputs: np.ndarray,
                  base_pose: np.ndarray | None = None, base_velocity: np.ndarray | None = None) -> np.ndarray:
    """Generalized applied force: gravity, the spring-dampers (tension
    k (length − free length) + c d(length)/dt along their line), the torsion springs and the inputs."""
    return _force_terms(system, q, v, inputs, base_pose, base_velocity)[0]


def force_tangents(system: System, q: np.ndarray, v: np.ndarray, inputs: np.ndarray):
    """(K_t, C_t) = (−∂f/∂q, −∂f/∂q̇) of the spring-dampers and torsion springs.

    The spring's stiffness along its line and its geometric stiffness (tension over
    length across it) are included; the dampers' geometric terms and the point
    forces' load stiffness are left out, which changes the Newton rate, not the solution.
    """
    _, k_t, c_t = _force_terms(system, q, v, inputs)
    return k_t, c_t


def joint_rate_jacobian(system: System) -> np.ndarray:
    """W with (relative angular velocities θ̇_b − θ̇_a of the revolute joints) = W q̇; constant."""
    nr, n = len(system.rev_names), system.coordinate_count
    w = np.zeros((nr, n + 3))
    k = np.arange(nr)
    w[k, 3 * system.rev_b + 2] += 1.0
    w[k, 3 * system.rev_a + 2] -= 1.0
    return w[:, :n]


def ground_load(system: System, q: np.ndarray, acceleration: np.ndarray, inputs: np.ndarray,
                from_outside: np.ndarray, origin) -> tuple[float, float, float]:
    """The load (Fx, Fz, moment about ``origin`` (x, z), x towards z) the system puts on the ground
    (the moving base) by the balance of momentum: Σ F_outside − Σ M q̈, the outside forces being
    gravity and the inputs flagged in ``from_outside`` (bool per input; False for inputs acting from
    the ground, such as a drive, whose reactions the ground takes with the joints').

    >>> s = compile_system([Body("rod", 2.0, 0.1, (0.5, 0.0))], [RevoluteJoint("pin", None, "rod", (0.0, 0.0))])
    >>> [round(x, 9) for x in ground_load(s, s.reference_q, np.zeros(3), np.zeros(0), np.zeros(0, bool), (0, 0))]
    [0.0, -19.6133, -9.80665]
    """
    return kernels.ground_load(q, acceleration, system.mass_diagonal, system.gravity_force, np.asarray(inputs, float),
                               np.asarray(from_outside, np.bool_), system.force_body, system.force_s,
                               system.force_dir, system.torque_a, system.torque_b, np.asarray(origin, float))


def spring_tensions(system: System, q: np.ndarray, v: np.ndarray, springs: np.ndarray, base_pose=None,
                    base_velocity=None) -> np.ndarray:
    """Tension [N] of the spring-dampers with the indices ``springs`` (positive: pulling their ends together).

    >>> s = compile_system([Body("mass", 1.0, 0.1, (0.0, -1.2))], [],
    ...                    [SpringDamper("hanger", None, (0.0, 0.0), "mass", (0.0, -1.2), 100.0, 2.0, 1.0)])
    >>> [round(float(x), 9) for x in spring_tensions(s, s.reference_q, np.array([0.0, -0.5, 0.0]), np.array([0]))]
    [21.0]
    """
    return kernels.spring_tensions(q, v, _base(base_pose), _base(base_velocity), np.asarray(springs, np.int64),
                                   system.spring_a, system.spring_b, system.spring_sa, system.spring_sb,
                                   system.spring_k, system.spring_c, system.spring_free_m)
