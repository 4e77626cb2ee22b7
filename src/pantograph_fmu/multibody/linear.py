"""The pantograph linearised about its nominal static state: receptance and equivalent lumped masses.

The planar linkage with rigid bodies has two degrees of freedom: the lower-arm
angle φ and the head's slide s on its suspension. The closed-form configuration
gives q(φ, s); with J = ∂q/∂(φ, s) (central differences), the reduced matrices
are M_r = Jᵀ M J, C_r = Jᵀ C_t J and K_r = −∂(Jᵀ f)/∂(φ, s), the last one by
differentiating the reduced generalized force itself, so the geometric stiffness
of the constraint forces is included exactly. They are then expressed in the
coordinates of a lumped model: z₁, the contact-strip height, and z₂ = z₁ − s,
the height the strip would have with the suspension at its static length (the
"frame" of the EN 50318 two-mass model).

>>> from pantograph_fmu.multibody.pantograph import build, default_parameters
>>> m, c, k = lumped_matrices(build(default_parameters()))
>>> round(float(k[0, 0]), 1)                        # the suspension: K = 3.93 N/mm
3930.0
"""
from __future__ import annotations

import numpy as np

from pantograph_fmu.multibody.model import applied_force, force_tangents
from pantograph_fmu.multibody.pantograph import Pantograph, configuration, lower_arm_angle_for_height


def coordinates(pantograph: Pantograph, lower_arm_angle_rad: float, slide_m: float) -> np.ndarray:
    """q of the pantograph at a lower-arm angle with the head slid ``slide_m`` up its guide from the static position."""
    config = configuration(pantograph.parameters, lower_arm_angle_rad)
    theta = config["angle"]["head_support"]
    q = []
    for name in pantograph.system.body_names:
        centre = np.array(config["centre"][name], float)
        if name == "head":
            centre = centre + slide_m * np.array([-np.sin(theta), np.cos(theta)])
        q += [centre[0], centre[1], config["angle"][name]]
    return np.array(q)


def _jacobian(pantograph: Pantograph, y: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    columns = []
    for i in range(2):
        d = np.zeros(2)
        d[i] = eps
        columns.append((coordinates(pantograph, *(y + d)) - coordinates(pantograph, *(y - d))) / (2 * eps))
    return np.column_stack(columns)


def reduced_matrices(pantograph: Pantograph):
    """(M_r, C_r, K_r, b, J) in (φ, s) at the nominal static state; b = ∂(contact height)/∂(φ, s), J = ∂q/∂(φ, s)."""
    s, p = pantograph.system, pantograph.parameters
    y0 = np.array([lower_arm_angle_for_height(p, p["drive.nominal_working_height_m"]), 0.0])
    u = pantograph.inputs(p["drive.static_contact_force_N"])
    zero_v = np.zeros(s.coordinate_count)

    def reduced_force(y):
        return _jacobian(pantograph, y).T @ applied_force(s, coordinates(pantograph, *y), zero_v, u)

    j = _jacobian(pantograph, y0)
    eps = 1e-5
    k_r = -np.column_stack([(reduced_force(y0 + d) - reduced_force(y0 - d)) / (2 * eps)
                            for d in np.eye(2) * eps])
    _, c_t = force_tangents(s, coordinates(pantograph, *y0), zero_v, u)
    unit_lift = np.zeros_like(u)
    unit_lift[s.input_index("contact_force_N")] = -1.0          # the input pushes down: −1 N lifts
    b = j.T @ (applied_force(s, coordinates(pantograph, *y0), zero_v, unit_lift)
               - applied_force(s, coordinates(pantograph, *y0), zero_v, np.zeros_like(u)))
    return j.T @ (s.mass_diagonal[:, None] * j), j.T @ c_t @ j, 0.5 * (k_r + k_r.T), b, j


def lumped_matrices(pantograph: Pantograph):
    """(M, C, K) in (z₁ contact-strip height, z₂ = z₁ − s): the multibody pantograph as two lumped masses
    (central differences: entries hold to about 1e-5 relative).

    An EN 50318-type two-mass model is M = diag(m₁, m₂),
    K = [[k₁, −k₁], [−k₁, k₁ + k₂]], C likewise; off-diagonal mass terms measure
    what such a model leaves out.
    """
    m_r, c_r, k_r, b, _ = reduced_matrices(pantograph)
    # z = A (φ, s) with z₁ = b·(φ, s) and z₂ = z₁ − s
    a = np.array([b, b - np.array([0.0, 1.0])])
    t = np.linalg.inv(a)
    return t.T @ m_r @ t, t.T @ c_r @ t, t.T @ k_r @ t


def receptance_m_per_N(pantograph: Pantograph, frequencies_Hz, linkage_stuck: bool = False) -> np.ndarray:
    """Complex contact-strip displacement per contact force (both upwards) at each frequency.

    ``linkage_stuck``: joint friction holds the linkage (small amplitudes below
    breakaway), and only the head moves on its suspension.
    """
    m, c, k = lumped_matrices(pantograph)
    if linkage_stuck:
        m, c, k = m[:1, :1], c[:1, :1], k[:1, :1]
    load = np.zeros(len(m))
    load[0] = 1.0
    omega = 2 * np.pi * np.asarray(frequencies_Hz, float)
    return np.array([np.linalg.solve(k - w * w * m + 1j * w * c, load)[0] for w in omega])


def base_transmissibility(pantograph: Pantograph, frequencies_Hz) -> np.ndarray:
    """Complex contact-strip height per heave of the base, at each frequency, under a constant contact force.

    The drive, the suspension and gravity act on the linkage relative to the base,
    so with y = (φ, s) relative to it, M_r ÿ + C_r ẏ + K_r y = −Jᵀ M e_z ü for a base
    heave u (e_z: every body moved up by 1 m). Jᵀ M e_z is not M_r times a lumped
    (1, 1): the arms turn about the base, they do not ride along like the head.
    """
    m_r, c_r, k_r, b, j = reduced_matrices(pantograph)
    heave = np.zeros(pantograph.system.coordinate_count)
    heave[1::3] = 1.0
    coupling = j.T @ (pantograph.system.mass_diagonal * heave)
    omega = 2 * np.pi * np.asarray(frequencies_Hz, float)
    return np.array([1.0 + b @ np.linalg.solve(k_r - w * w * m_r + 1j * w * c_r, w * w * coupling) for w in omega])


def modes(pantograph: Pantograph):
    """Undamped natural frequencies [Hz] and mode shapes (columns, in (z₁, z₂), z₁ normalised to 1)."""
    m, _, k = lumped_matrices(pantograph)
    eigenvalues, shapes = np.linalg.eig(np.linalg.solve(m, k))
    order = np.argsort(eigenvalues.real)
    shapes = shapes[:, order].real
    return np.sqrt(np.maximum(eigenvalues.real[order], 0.0)) / (2 * np.pi), shapes / shapes[0]


def equivalent_two_mass(pantograph: Pantograph) -> dict:
    """EN 50318-style parameters (m₁, m₂, k₁, k₂, c₁, c₂) of the lumped matrices, and the coupling they omit."""
    m, c, k = lumped_matrices(pantograph)
    return {"head.mass_kg": m[0, 0] + m[0, 1], "frame.mass_kg": m[1, 1] + m[0, 1],
            "head.stiffness_N_per_m": -k[0, 1], "frame.stiffness_N_per_m": k[1, 1] + k[0, 1],
            "head.damping_Ns_per_m": -c[0, 1], "frame.damping_Ns_per_m": c[1, 1] + c[0, 1],
            "mass_coupling_kg": m[0, 1]}
