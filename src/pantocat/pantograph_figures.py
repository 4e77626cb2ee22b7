"""What pantograph engineers look at first, for the multibody pantograph (``pantocat pantograph ...``).

- :func:`draw_linkage`: the kinematic chain to scale at the lowest, nominal and
  highest working heights, with the head's levelness and track over the range.
- :func:`static_characteristic_sweep`: the static contact force against working
  height, raising and lowering, from a slow sweep with the time integrator (the
  model's own stick–slip), beside the statics with their friction bounds.
- :func:`identify`: the head's receptance and apparent mass at the nominal height
  (linkage sliding and stuck) against the EN 50318 and DSA 380 lumped models, the
  modes, and the equivalent two- and three-mass parameters fitted to it.

The physics is in :mod:`pantograph_fmu.multibody`; this module evaluates and plots it.
Figures are drawn on matplotlib's Agg canvas directly, as :mod:`pantocat.plots` does.

>>> import numpy as np
>>> en50318 = ChainModel.from_en50318()
>>> bool(abs(en50318.receptance_m_per_N([0.0])[0] - (1 / 4200 + 1 / 50)) < 1e-15)   # springs in series
True
>>> rigid = ChainModel("head on a rigid frame", (7.0, 5.0, 1.0), (3930.0, np.inf, 50.0), (0.5, 0.0, 0.0))
>>> rigid.matrices()[0].diagonal().tolist()
[7.0, 6.0]
"""
from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy.optimize import least_squares

from modelkit.parameters import ParameterError, ParameterSet, parse_assignment
from pantograph_fmu.multibody import linear
from pantograph_fmu.multibody.integrator import Stepper, scheme_parameters, static_equilibrium
from pantograph_fmu.multibody.pantograph import (
    Pantograph, build, configuration, default_parameters, lower_arm_angle_for_height, static_characteristic)
from pantograph_fmu.parameters import default_parameters as en50318_parameters


# ---------------------------------------------------------------- inputs and outputs

def multibody_parameters(assignments=()) -> ParameterSet:
    """The multibody pantograph's parameters with ``NAME=VALUE`` overrides (names as in its parameter file).

    >>> multibody_parameters(["friction.enabled=false"])["friction.enabled"]
    False
    """
    p = default_parameters()
    for text in assignments:
        name, value = parse_assignment(text)
        try:
            p.override(name, value)
        except ParameterError as err:
            raise ParameterError(f"--set {text}: {err}") from None
    return p


def check_output_file(option: str, path: Path, suffix: str) -> None:
    """Refuse an output file that cannot be written, before any computation."""
    if path.suffix.lower() != suffix:
        raise ValueError(f"{option} {path}: expected a file name ending in {suffix}")
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a directory, expected a file name")
    if not path.parent.is_dir():
        raise ValueError(f"{option} {path}: the directory {path.parent} does not exist")
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"{option} {path}: not writable")


def check_output_dir(option: str, path: Path) -> None:
    """Refuse an output folder that is a file or cannot be created or written; create it."""
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} {path}: is a file, expected a folder")
    if not path.exists():
        if not path.parent.is_dir():
            raise ValueError(f"{option} {path}: the directory {path.parent} does not exist")
        try:
            path.mkdir()
        except OSError as err:
            raise ValueError(f"{option} {path}: cannot create ({err.strerror})") from None
    if not os.access(path, os.W_OK):
        raise ValueError(f"{option} {path}: not writable")


def _save(figure: Figure, option: str, path: Path) -> None:
    try:
        figure.savefig(path)
    except OSError as err:
        raise ValueError(f"{option} {path}: cannot write ({err.strerror})") from None


def _write_text(option: str, path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise ValueError(f"{option} {path}: cannot write ({err.strerror})") from None


def _new_figure(width_in: float, height_in: float) -> Figure:
    figure = Figure(figsize=(width_in, height_in), dpi=120, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


# ---------------------------------------------------------------- the linkage drawn

BODY_COLOURS = {"base frame": "0.35", "lower arm": "tab:blue", "upper arm": "tab:red",
                "lower guide (coupling) rod": "tab:green", "upper guide rod": "tab:purple",
                "head support": "tab:brown", "head suspension": "tab:olive", "head with strips": "black"}
JOINT_LETTERS = {"lower_arm_pivot": "A", "knee": "B", "knee_lever": "C", "guide_rod_pivot": "D",
                 "head_pivot": "E", "upper_rod_lower": "F", "upper_rod_head": "G"}
HEAD_HALF_LENGTH_M = 0.22      # drawing only: the head's extent along the track
STRIP_OFFSET_M = 0.15          # drawing only: the two collector strips 0.3 m apart (head.inertia_kgm2's source)


def linkage_points(p: ParameterSet, lower_arm_angle_rad: float, slide_m: float = 0.0) -> dict:
    """Joint points of the closed-form configuration, with the head slid ``slide_m`` up its guide."""
    config = configuration(p, lower_arm_angle_rad)
    points = dict(config["points"])
    theta = config["angle"]["head_support"]
    up = np.array([-np.sin(theta), np.cos(theta)])
    for name in ("head_centre", "contact"):
        points[name] = points[name] + slide_m * up
    points["head_pitch_rad"] = config["angle"]["head"]
    return points


def head_track(p: ParameterSet, count: int = 57) -> dict:
    """Head pitch and contact-strip position over the working range (closed-form configurations)."""
    heights = np.linspace(p["working_range.lowest_m"], p["working_range.highest_m"], count)
    pitch, x = [], []
    for height in heights:
        config = configuration(p, lower_arm_angle_for_height(p, height))
        pitch.append(np.degrees(config["angle"]["head"]))
        x.append(config["points"]["contact"][0])
    x = np.array(x)
    nominal_x = configuration(p, lower_arm_angle_for_height(p, p["drive.nominal_working_height_m"]))["points"][
        "contact"][0]
    return {"working_height_m": heights, "head_pitch_deg": np.array(pitch), "contact_x_m": x,
            "max_abs_head_pitch_deg": float(np.abs(pitch).max()),
            "max_track_deviation_from_vertical_mm": float(1e3 * np.abs(x - nominal_x).max()),
            "track_x_spread_mm": float(1e3 * np.ptp(x))}


def _spring(axes, start, end, colour, coils: int = 6, width_m: float = 0.03, **style) -> None:
    start, end = np.asarray(start), np.asarray(end)
    along = end - start
    length = np.linalg.norm(along)
    across = np.array([-along[1], along[0]]) / length
    s = np.linspace(0.15, 0.85, 2 * coils + 1)
    zig = np.array([start + si * along + (width_m * (-1) ** k if 0 < k < 2 * coils else 0.0) * across
                    for k, si in enumerate(s)])
    line = np.vstack([start, zig, end])
    axes.plot(line[:, 0], line[:, 1], color=colour, **style)


def _draw_chain(axes, pts: dict, colours: dict, linewidth: float, alpha: float = 1.0, joints: bool = True) -> dict:
    """Draw one configuration; return a point on each body (for labels)."""
    a, b, c, d = pts["lower_arm_pivot"], pts["knee"], pts["knee_lever"], pts["guide_rod_pivot"]
    e, f, g = pts["head_pivot"], pts["upper_rod_lower"], pts["upper_rod_head"]
    centre, contact = pts["head_centre"], pts["contact"]
    theta = pts["head_pitch_rad"]
    along = np.array([np.cos(theta), np.sin(theta)])
    up = np.array([-np.sin(theta), np.cos(theta)])
    style = dict(solid_capstyle="round", alpha=alpha)

    def line(body, *points, width=linewidth):
        xy = np.array(points)
        axes.plot(xy[:, 0], xy[:, 1], color=colours[body], linewidth=width, **style)

    # the lower arm's bracket for F starts on the arm where F's offset meets it
    arm = (b - a) / np.linalg.norm(b - a)
    foot = b + arm * float(np.dot(f - b, arm))
    line("lower arm", a, b)
    line("lower arm", foot, f, width=0.6 * linewidth)
    line("upper arm", c, b, e)
    line("lower guide (coupling) rod", d, c, width=0.6 * linewidth)
    line("upper guide rod", f, g, width=0.6 * linewidth)
    line("head support", g, e, width=0.8 * linewidth)
    _spring(axes, e, centre - 0.02 * up, colours["head suspension"], linewidth=0.5 * linewidth, alpha=alpha)
    bar = np.array([centre - HEAD_HALF_LENGTH_M * along, centre + HEAD_HALF_LENGTH_M * along])
    line("head with strips", *bar)
    strip_top = contact - centre
    for side in (-1, 1):
        foot_strip = centre + side * STRIP_OFFSET_M * along
        line("head with strips", foot_strip, foot_strip + strip_top, width=1.6 * linewidth)
    if joints:
        for name, letter in JOINT_LETTERS.items():
            axes.plot(*pts[name], marker="o", markersize=2.2 * linewidth, markerfacecolor="white",
                      markeredgecolor="black", markeredgewidth=0.8, alpha=alpha, zorder=5)
    return {"lower arm": (a + b) / 2, "upper arm": 0.5 * (b + e), "lower guide (coupling) rod": 0.4 * d + 0.6 * c,
            "upper guide rod": 0.5 * (f + g), "head support": 0.5 * (e + g), "head suspension": 0.5 * (e + centre),
            "head with strips": centre + HEAD_HALF_LENGTH_M * along}


def draw_linkage(p: ParameterSet, path: Path) -> dict:
    """The chain to scale at the lowest, nominal and highest working heights; returns the head track summary."""
    heights = {"lowest": p["working_range.lowest_m"], "nominal": p["drive.nominal_working_height_m"],
               "highest": p["working_range.highest_m"]}
    track = head_track(p)
    figure = _new_figure(9.0, 8.0)
    axes = figure.add_subplot()
    grey = {body: "0.62" for body in BODY_COLOURS}
    for which in ("lowest", "highest"):
        pts = linkage_points(p, lower_arm_angle_for_height(p, heights[which]))
        _draw_chain(axes, pts, grey, linewidth=1.6, alpha=0.9)
        axes.annotate(f"{which}:\n{heights[which]:.1f} m", pts["contact"] + [-0.3, -0.02], ha="right",
                      va="center", fontsize="small", color="0.3")
    pts = linkage_points(p, lower_arm_angle_for_height(p, heights["nominal"]))
    anchors = _draw_chain(axes, pts, BODY_COLOURS, linewidth=3.0)
    axes.annotate(f"nominal:\n{heights['nominal']:.1f} m", pts["contact"] + [-0.3, -0.02], ha="right", va="center",
                  fontsize="small", fontweight="bold")
    # base frame: pivots A and D on a frame standing on the mounting plane (the roof)
    a, d = pts["lower_arm_pivot"], pts["guide_rod_pivot"]
    frame = np.array([d, a, [a[0] + 0.12, 0.0], d])
    axes.fill(frame[:, 0], frame[:, 1], color=BODY_COLOURS["base frame"], alpha=0.35, linewidth=0)
    axes.plot(frame[:, 0], frame[:, 1], color=BODY_COLOURS["base frame"], linewidth=2.0)
    axes.axhline(0.0, color="0.2", linewidth=1.0)
    anchors["base frame"] = 0.5 * (a + d)
    for name, letter in JOINT_LETTERS.items():
        axes.annotate(letter, pts[name], xytext=(5, 4), textcoords="offset points", fontsize="small",
                      fontweight="bold")
    # label positions relative to each body's anchor [m], chosen for the default geometry
    offsets = {"base frame": (-0.3, 0.25), "lower arm": (0.25, -0.35), "upper arm": (0.35, 0.15),
               "lower guide (coupling) rod": (0.35, -0.3), "upper guide rod": (0.3, 0.14),
               "head support": (-0.25, -0.1), "head suspension": (-0.35, 0.0), "head with strips": (0.35, 0.05)}
    for body, anchor in anchors.items():
        dx, dz = offsets[body]
        axes.annotate(body, anchor, xytext=anchor + np.array([dx, dz]), color=BODY_COLOURS[body],
                      fontsize="small", fontweight="bold", ha="right" if dx < -0.2 else "center", va="center",
                      arrowprops=dict(arrowstyle="-", color=BODY_COLOURS[body], linewidth=0.8))
    contact_track = []
    for height in track["working_height_m"]:
        contact_track.append(configuration(p, lower_arm_angle_for_height(p, height))["points"]["contact"])
    contact_track = np.array(contact_track)
    axes.plot(contact_track[:, 0], contact_track[:, 1], color="tab:orange", linewidth=1.2, linestyle=":",
              label="contact-strip track over the working range")
    axes.plot([], [], color="0.62", linewidth=1.6, label="lowest and highest working heights")
    axes.plot([], [], marker="o", linestyle="none", markerfacecolor="white", markeredgecolor="black",
              label="revolute joints A–G")
    axes.text(0.98, 0.98,
              f"over {heights['lowest']:.1f}–{heights['highest']:.1f} m:\n"
              f"head pitch within ±{track['max_abs_head_pitch_deg']:.2f}°\n"
              f"contact strip within {track['max_track_deviation_from_vertical_mm']:.1f} mm of the vertical\n"
              f"through its nominal position", transform=axes.transAxes, va="top", ha="right", fontsize="small",
              bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.7"))
    axes.set_aspect("equal")
    axes.set_xlim(-1.25, 1.95)
    axes.set_xlabel("x, along the track [m] (origin below the lower-arm pivot A)")
    axes.set_ylabel("z, above the base's mounting plane [m]")
    axes.set_title("The multibody pantograph to scale at its lowest, nominal and highest working heights")
    axes.legend(loc="lower right", fontsize="small")
    axes.grid(True, color="0.9")
    _save(figure, "--out", path)
    return track


# ---------------------------------------------------------------- static characteristic

SWEEP_MEAN_SPEED_M_PER_S = 0.01     # the slow sweep of tests/test_multibody_pantograph.py (10 mm/s)
SWEEP_STEP_S = 5e-3                 # quasi-static: the head suspension's 5.8 Hz mode has 34 steps per period
SWEEP_SCHEME = scheme_parameters("hht", hht_alpha=0.05)


def static_characteristic_sweep(pantograph: Pantograph, mean_speed_m_per_s: float = SWEEP_MEAN_SPEED_M_PER_S,
                                step_s: float = SWEEP_STEP_S, statics_points: int = 57) -> dict:
    """The wire holding the contact strip moves lowest → highest → lowest working height; its force is the
    static contact force.

    The path is one period of a cosine (mean speed ``mean_speed_m_per_s``, at rest at both ends), so the
    sweep starts and reverses without a jolt. The friction-free statics and their friction bounds
    (:func:`static_characteristic`) are returned beside it on ``statics_points`` heights.
    """
    p, held = pantograph.parameters, pantograph.held_system
    low, high = p["working_range.lowest_m"], p["working_range.highest_m"]
    half, middle = (high - low) / 2, (high + low) / 2
    period = 4 * half / mean_speed_m_per_s
    omega = 2 * np.pi / period
    t = np.arange(1, int(round(period / step_s)) + 1) * step_s
    target = middle - half * np.cos(omega * t)
    q0, _ = static_equilibrium(held, held.reference_q, pantograph.inputs(0.0), np.array([low]))
    stepper = Stepper(held, SWEEP_SCHEME, friction=pantograph.friction)
    state = stepper.initial_state(q0, np.zeros(held.coordinate_count), pantograph.inputs(0.0),
                                  driver_acceleration=np.array([half * omega ** 2]))
    force = np.empty_like(t)
    u = pantograph.inputs(0.0)
    for i, z in enumerate(target):
        state = stepper.step(state, step_s, u, np.array([z]))
        force[i] = state.multipliers_N[-1]
    grid = np.linspace(low, high, statics_points)
    frictionless, half_width = static_characteristic(pantograph, grid)
    return {"time_s": t, "working_height_m": target, "contact_force_N": force, "raising": t < period / 2,
            "statics_height_m": grid, "frictionless_N": frictionless, "friction_half_width_N": half_width,
            "mean_speed_m_per_s": mean_speed_m_per_s, "step_s": step_s, "friction": pantograph.friction}


def branches_at(sweep: dict, height_m: float, band_m: float = 0.01) -> dict:
    """Mean sweep force raising and lowering within ±``band_m`` of a height, and the statics' prediction."""
    near = np.abs(sweep["working_height_m"] - height_m) < band_m
    raising = float(np.mean(sweep["contact_force_N"][near & sweep["raising"]]))
    lowering = float(np.mean(sweep["contact_force_N"][near & ~sweep["raising"]]))
    frictionless = float(np.interp(height_m, sweep["statics_height_m"], sweep["frictionless_N"]))
    half_width = float(np.interp(height_m, sweep["statics_height_m"], sweep["friction_half_width_N"]))
    return {"working_height_m": height_m, "raising_N": raising, "lowering_N": lowering, "width_N": lowering - raising,
            "frictionless_N": frictionless, "predicted_width_N": 2 * half_width}


def plot_characteristic(sweep: dict, nominal: dict, path: Path) -> None:
    figure = _new_figure(9.0, 6.0)
    axes = figure.add_subplot()
    z, force, raising = sweep["working_height_m"], sweep["contact_force_N"], sweep["raising"]
    speed_mm = 1e3 * sweep["mean_speed_m_per_s"]
    if sweep["friction"]:
        axes.plot(z[raising], force[raising], color="tab:red", linewidth=3.0, alpha=0.6,
                  label=f"raising (time integration, {speed_mm:g} mm/s mean)")
        axes.plot(z[~raising], force[~raising], color="tab:blue", linewidth=3.0, alpha=0.6,
                  label=f"lowering (time integration, {speed_mm:g} mm/s mean)")
    else:
        axes.plot(z, force, color="tab:red", linewidth=3.0, alpha=0.6,
                  label=f"raising and lowering (time integration, {speed_mm:g} mm/s mean, friction off)")
    grid, frictionless, half_width = sweep["statics_height_m"], sweep["frictionless_N"], sweep["friction_half_width_N"]
    axes.plot(grid, frictionless, color="black", linewidth=1.2, label="statics without friction")
    if sweep["friction"]:
        axes.plot(grid, frictionless - half_width, color="black", linestyle="--", linewidth=0.9, zorder=3,
                  label="statics ∓ joint-friction bound (virtual work)")
        axes.plot(grid, frictionless + half_width, color="black", linestyle="--", linewidth=0.9, zorder=3)
    axes.plot([nominal["working_height_m"]], [nominal["frictionless_N"]], marker="o", color="black")
    axes.annotate(f"{nominal['frictionless_N']:.1f} N at {nominal['working_height_m']:g} m\n"
                  f"raising {nominal['raising_N']:.1f} N, lowering {nominal['lowering_N']:.1f} N\n"
                  f"width {nominal['width_N']:.1f} N (friction bounds: {nominal['predicted_width_N']:.1f} N)",
                  (nominal["working_height_m"], nominal["frictionless_N"]), xytext=(20, 40),
                  textcoords="offset points", fontsize="small",
                  bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.7"),
                  arrowprops=dict(arrowstyle="-", color="0.4"))
    axes.set_xlabel("working height (contact strip above the base) [m]")
    axes.set_ylabel("static contact force [N]")
    axes.set_title("Static characteristic of the multibody pantograph"
                   + (" (joint friction: hysteresis loop)" if sweep["friction"] else " (joint friction off)"))
    axes.legend(loc="upper right", fontsize="small")
    axes.grid(True, color="0.9")
    _save(figure, "--out", path)


def write_characteristic_csv(sweep: dict, path: Path, every: int = 20) -> None:
    """The sweep every ``every`` steps with the statics interpolated at its heights."""
    rows = []
    for i in range(every - 1, len(sweep["time_s"]), every):
        z = sweep["working_height_m"][i]
        frictionless = np.interp(z, sweep["statics_height_m"], sweep["frictionless_N"])
        half_width = np.interp(z, sweep["statics_height_m"], sweep["friction_half_width_N"])
        rows.append([f"{sweep['time_s'][i]:.3f}", f"{z:.6f}", "raising" if sweep["raising"][i] else "lowering",
                     f"{sweep['contact_force_N'][i]:.4f}", f"{frictionless:.4f}", f"{frictionless - half_width:.4f}",
                     f"{frictionless + half_width:.4f}"])
    try:
        with path.open("w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream)
            writer.writerow(["time_s", "working_height_m", "direction", "contact_force_N",
                             "static_force_frictionless_N", "static_force_raising_bound_N",
                             "static_force_lowering_bound_N"])
            writer.writerows(rows)
    except OSError as err:
        raise ValueError(f"--csv {path}: cannot write ({err.strerror})") from None


# ---------------------------------------------------------------- frequency response and lumped models

@dataclass(frozen=True)
class ChainModel:
    """Lumped masses in a chain: head m₁ –(k₁, c₁)– m₂ –(k₂, c₂)– … –(k_n, c_n)– the base (fixed).

    An infinite stiffness joins two masses rigidly (its damper then does nothing).
    """

    name: str
    masses_kg: tuple
    stiffnesses_N_per_m: tuple
    dampings_Ns_per_m: tuple

    @classmethod
    def from_en50318(cls) -> "ChainModel":
        p = en50318_parameters()
        return cls("EN 50318 two-mass", (p["head.mass_kg"], p["frame.mass_kg"]),
                   (p["head.stiffness_N_per_m"], p["frame.stiffness_N_per_m"]),
                   (p["head.damping_Ns_per_m"], p["frame.damping_Ns_per_m"]))

    def _joined(self) -> "ChainModel":
        masses, stiffnesses, dampings = [self.masses_kg[0]], [], []
        for mass, k, c in zip(self.masses_kg[1:], self.stiffnesses_N_per_m[:-1], self.dampings_Ns_per_m[:-1]):
            if np.isinf(k):
                masses[-1] += mass
            else:
                masses.append(mass)
                stiffnesses.append(k)
                dampings.append(c)
        stiffnesses.append(self.stiffnesses_N_per_m[-1])
        dampings.append(self.dampings_Ns_per_m[-1])
        return ChainModel(self.name, tuple(masses), tuple(stiffnesses), tuple(dampings))

    def matrices(self):
        """(M, C, K) of the chain, rigid joints merged."""
        joined = self._joined()
        n = len(joined.masses_kg)

        def banded(values):
            a = np.zeros((n, n))
            for i, v in enumerate(values):          # element i joins mass i to mass i + 1 (or the base)
                a[i, i] += v
                if i + 1 < n:
                    a[i + 1, i + 1] += v
                    a[i, i + 1] -= v
                    a[i + 1, i] -= v
            return a
        return np.diag(joined.masses_kg), banded(joined.dampings_Ns_per_m), banded(joined.stiffnesses_N_per_m)

    def receptance_m_per_N(self, frequencies_Hz) -> np.ndarray:
        """Complex head displacement per head force (both upwards)."""
        m, c, k = self.matrices()
        load = np.zeros(len(m))
        load[0] = 1.0
        return np.array([np.linalg.solve(k - w * w * m + 1j * w * c, load)[0]
                         for w in 2 * np.pi * np.asarray(frequencies_Hz, float)])

    def natural_frequencies_Hz(self) -> list[float]:
        m, _, k = self.matrices()
        return [float(f) for f in np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(m, k)).real)) / (2 * np.pi)]

    def mode_shapes(self) -> np.ndarray:
        """Undamped mode shapes (columns, lowest first), head displacement normalised to 1."""
        m, _, k = self.matrices()
        values, shapes = np.linalg.eig(np.linalg.solve(m, k))
        shapes = shapes[:, np.argsort(values.real)].real
        return shapes / shapes[0]

    def as_dict(self) -> dict:
        return {"masses_kg": list(self.masses_kg),
                "stiffnesses_N_per_m": [None if np.isinf(k) else k for k in self.stiffnesses_N_per_m],
                "dampings_Ns_per_m": list(self.dampings_Ns_per_m),
                "natural_frequencies_Hz": self.natural_frequencies_Hz()}


# /work/shared/reference/multidomain.md, "Lumped data of other pantographs": head, upper frame, lower frame
DSA380 = ChainModel("DSA 380 three-mass", (7.12, 6.0, 5.8), (9430.0, 14100.0, 0.1), (0.0, 0.0, 70.0))

RESPONSE_FREQUENCIES_HZ = np.linspace(0.02, 20.0, 1000)
FIT_FREQUENCIES_HZ = np.geomspace(0.05, 20.0, 40)
FIT_CLEARANCE = 0.05            # fit points within 5 % of a multibody natural frequency are left out
IDENTIFY_FIGURE = "multibody_pantograph_identify.png"     # the figure's name in identify's --out-dir
UPPER_FRAME_BODIES = ("head_support", "upper_arm", "upper_guide_rod")
LOWER_FRAME_BODIES = ("lower_arm", "lower_guide_rod")


def fit_points_Hz(pantograph: Pantograph) -> np.ndarray:
    """The fit frequencies, clear of the (barely damped) resonances, where a relative error is ill-conditioned."""
    natural, _ = linear.modes(pantograph)
    clear = np.all(np.abs(FIT_FREQUENCIES_HZ[:, None] / natural[None, :] - 1.0) > FIT_CLEARANCE, axis=1)
    return FIT_FREQUENCIES_HZ[clear]


def fit_two_mass(frequencies_Hz, receptance_m_per_N, start: ChainModel) -> ChainModel:
    """Least squares on the complex receptance, residuals relative to its magnitude, from ``start``.

    Masses and stiffnesses are fitted as logarithms (positive), the dampings as they are (≥ 0).
    """
    target = np.asarray(receptance_m_per_N)

    def model(x):
        return ChainModel("two-mass fit", tuple(np.exp(x[:2])), tuple(np.exp(x[2:4])), tuple(x[4:]))

    def residual(x):
        error = (model(x).receptance_m_per_N(frequencies_Hz) - target) / np.abs(target)
        return np.concatenate([error.real, error.imag])

    x0 = np.concatenate([np.log(start.masses_kg), np.log(start.stiffnesses_N_per_m), start.dampings_Ns_per_m])
    lower = np.concatenate([np.full(4, -np.inf), np.zeros(2)])
    solution = least_squares(residual, x0, bounds=(lower, np.inf), x_scale="jac", xtol=1e-14, ftol=1e-14,
                             gtol=1e-14, max_nfev=2000)
    return model(solution.x)


def frame_mass_shares_kg(pantograph: Pantograph) -> dict:
    """Each linkage body's share of the frame's apparent mass: its kinetic energy (×2) when the frame and
    the head rise at 1 m/s together (suspension at rest)."""
    _, _, _, b, j = linear.reduced_matrices(pantograph)
    # (φ, s) rates for ż₁ = ż₂ = 1: ṡ = 0, b·(φ̇, 0) = 1
    rates = j @ np.array([1.0 / b[0], 0.0])
    energy = pantograph.system.mass_diagonal * rates ** 2
    return {name: float(energy[3 * i:3 * i + 3].sum()) for i, name in enumerate(pantograph.system.body_names)}


def three_mass_from(two_mass: ChainModel, shares_kg: dict) -> ChainModel:
    """The three-mass chain of the rigid linkage: the frame mass split into upper and lower frame by the
    bodies' kinetic-energy shares, joined rigidly (a rigid linkage has no frame elasticity)."""
    upper = sum(shares_kg[b] for b in UPPER_FRAME_BODIES)
    lower = sum(shares_kg[b] for b in LOWER_FRAME_BODIES)
    frame = two_mass.masses_kg[1]
    return ChainModel("multibody three-mass", (two_mass.masses_kg[0], frame * upper / (upper + lower),
                                               frame * lower / (upper + lower)),
                      (two_mass.stiffnesses_N_per_m[0], np.inf, two_mass.stiffnesses_N_per_m[1]),
                      (two_mass.dampings_Ns_per_m[0], 0.0, two_mass.dampings_Ns_per_m[1]))


def identify(pantograph: Pantograph) -> dict:
    """Receptance, apparent mass and modes of the head at the nominal height; the lumped models beside them."""
    p = pantograph.parameters
    f = RESPONSE_FREQUENCIES_HZ
    sliding = linear.receptance_m_per_N(pantograph, f)
    stuck = linear.receptance_m_per_N(pantograph, f, linkage_stuck=True)
    points = fit_points_Hz(pantograph)
    en50318 = ChainModel.from_en50318()
    two_mass = fit_two_mass(points, linear.receptance_m_per_N(pantograph, points), en50318)
    shares = frame_mass_shares_kg(pantograph)
    three_mass = three_mass_from(two_mass, shares)
    natural, shapes = linear.modes(pantograph)
    m, _, k = linear.lumped_matrices(pantograph)
    fit_error = np.abs(two_mass.receptance_m_per_N(points) / linear.receptance_m_per_N(pantograph, points) - 1)
    static = {"sliding": float(linear.receptance_m_per_N(pantograph, [0.0])[0].real),
              "stuck": float(linear.receptance_m_per_N(pantograph, [0.0], linkage_stuck=True)[0].real)}
    return {
        "working_height_m": p["drive.nominal_working_height_m"],
        "static_contact_force_N": p["drive.static_contact_force_N"],
        "friction": pantograph.friction,
        "static_receptance_m_per_N": static,
        "static_stiffness_N_per_m": {key: 1.0 / value for key, value in static.items()},
        "modes": {
            "sliding": [{"frequency_Hz": float(fn), "head": 1.0, "frame": float(shape[1])}
                        for fn, shape in zip(natural, shapes.T)],
            "stuck": [{"frequency_Hz": float(np.sqrt(k[0, 0] / m[0, 0]) / (2 * np.pi)), "head": 1.0, "frame": 0.0}]},
        "two_mass_fit": {**two_mass.as_dict(), "fit_frequencies_Hz": points.tolist(),
                         "max_relative_error_at_fit_points": float(fit_error.max()),
                         "method": "least squares on the complex receptance at the fit frequencies, residuals "
                                   "relative to |H|, from the EN 50318 parameters"},
        "two_mass_projection": linear.equivalent_two_mass(pantograph),
        "three_mass": {**three_mass.as_dict(), "frame_mass_shares_kg": shares,
                       "method": "the two-mass fit with its frame mass split by the linkage bodies' kinetic "
                                 "energy (upper: " + ", ".join(UPPER_FRAME_BODIES) + "; lower: "
                                 + ", ".join(LOWER_FRAME_BODIES) + "); upper-lower stiffness rigid (null): "
                                 "a rigid linkage has no frame elasticity, the head receptance shows two modes"},
        "en50318": en50318.as_dict(),
        "dsa380": DSA380.as_dict(),
        "response": {"frequencies_Hz": f.tolist(),
                     **{f"{name}_receptance_m_per_N": {"real": h.real.tolist(), "imag": h.imag.tolist()}
                        for name, h in (("sliding", sliding), ("stuck", stuck),
                                        ("en50318", en50318.receptance_m_per_N(f)),
                                        ("dsa380", DSA380.receptance_m_per_N(f)))}},
    }


def _format(value, digits: int = 4) -> str:
    """A table cell: None is a rigid joint; a fitted damping below 1e-6 is shown as zero with its value."""
    if value is None:
        return "rigid"
    if 0 < abs(value) < 1e-6:
        return f"≈ 0 ({value:.0e})"
    return f"{value:.{digits}g}"


def format_identify_table(result: dict) -> str:
    """The lumped parameters side by side (Markdown)."""
    two, three, en, dsa = result["two_mass_fit"], result["three_mass"], result["en50318"], result["dsa380"]

    def row(label, *cells):
        return f"| {label} | " + " | ".join(cells) + " |"

    def two_mass(model, index, key):
        return _format(model[key][index])

    lines = ["| | multibody, two-mass fit | multibody, three-mass | EN 50318 two-mass | DSA 380 three-mass |",
             "|---|---|---|---|---|",
             row("head mass m₁ [kg]", *(_format(m["masses_kg"][0]) for m in (two, three, en, dsa))),
             row("frame mass [kg] (upper + lower)", _format(two["masses_kg"][1]),
                 f"{_format(three['masses_kg'][1])} + {_format(three['masses_kg'][2])}", _format(en["masses_kg"][1]),
                 f"{_format(dsa['masses_kg'][1])} + {_format(dsa['masses_kg'][2])}"),
             row("head suspension k₁ [N/m]", *(_format(m["stiffnesses_N_per_m"][0]) for m in (two, three, en, dsa))),
             row("upper–lower frame k₂ [N/m]", "–", _format(three["stiffnesses_N_per_m"][1]), "–",
                 _format(dsa["stiffnesses_N_per_m"][1])),
             row("frame–base stiffness [N/m]", *(_format(m["stiffnesses_N_per_m"][-1]) for m in (two, three, en, dsa))),
             row("head damping c₁ [N·s/m]", *(_format(m["dampings_Ns_per_m"][0], 3) for m in (two, three, en, dsa))),
             row("upper–lower frame c₂ [N·s/m]", "–", "–", "–", _format(dsa["dampings_Ns_per_m"][1], 3)),
             row("frame–base damping [N·s/m]", *(_format(m["dampings_Ns_per_m"][-1], 3) for m in (two, three, en, dsa))),
             row("natural frequencies [Hz]",
                 *(", ".join(f"{fn:.2f}" for fn in m["natural_frequencies_Hz"]) for m in (two, three, en, dsa)))]
    return "\n".join(lines)


def format_identify_summary(result: dict) -> str:
    sliding = ", ".join(f"{m['frequency_Hz']:.2f} Hz (frame/head {m['frame']:+.3f})" for m in result["modes"]["sliding"])
    stuck = result["modes"]["stuck"][0]["frequency_Hz"]
    return (f"head at the nominal working height {result['working_height_m']:g} m "
            f"({result['static_contact_force_N']:g} N):\n"
            f"  static stiffness {result['static_stiffness_N_per_m']['sliding']:.2f} N/m with the linkage sliding, "
            f"{result['static_stiffness_N_per_m']['stuck']:.1f} N/m stuck\n"
            f"  modes sliding: {sliding}; stuck: {stuck:.2f} Hz (the head on its suspension)\n"
            f"  two-mass fit at {len(result['two_mass_fit']['fit_frequencies_Hz'])} frequencies: largest relative "
            f"receptance error {result['two_mass_fit']['max_relative_error_at_fit_points']:.1e}")


def _mode_panel(axes, pantograph: Pantograph, shape_z: np.ndarray, frequency_Hz: float, title: str) -> None:
    """The linkage at nominal (grey) and displaced by a mode shape in (z₁, z₂), scaled for the eye."""
    p = pantograph.parameters
    _, _, _, b, _ = linear.reduced_matrices(pantograph)
    phi0 = lower_arm_angle_for_height(p, p["drive.nominal_working_height_m"])
    slide = shape_z[0] - shape_z[1]                     # s = z₁ − z₂
    rate = (shape_z[0] - b[1] * slide) / b[0]           # z₁ = b·(φ, s)
    scale = 0.25 / max(abs(shape_z[0]), abs(shape_z[1]))  # the larger displacement drawn as 0.25 m
    nominal = linkage_points(p, phi0)
    grey = {body: "0.7" for body in BODY_COLOURS}
    _draw_chain(axes, nominal, grey, linewidth=1.5, joints=False)
    for sign, alpha in ((1, 1.0), (-1, 0.45)):
        _draw_chain(axes, linkage_points(p, phi0 + sign * scale * rate, sign * scale * slide), BODY_COLOURS,
                    linewidth=1.8, alpha=alpha, joints=False)
    axes.set_aspect("equal")
    axes.set_title(f"{title}: {frequency_Hz:.2f} Hz, head 1, frame {shape_z[1]:+.3f}\n"
                   f"grey: static; colour: ± the mode (larger motion drawn 0.25 m)",
                   fontsize="medium")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("z [m]")
    axes.grid(True, color="0.9")


def plot_identify(result: dict, pantograph: Pantograph, path: Path) -> None:
    """Receptance magnitude and phase, apparent mass, and the mode shapes."""
    f = np.array(result["response"]["frequencies_Hz"])
    curves = []
    for key, label, style in (("sliding", "multibody, linkage sliding (no friction)", dict(color="tab:blue")),
                              ("stuck", "multibody, linkage stuck (friction holding)",
                               dict(color="tab:blue", linestyle="--")),
                              ("en50318", "EN 50318 two-mass", dict(color="tab:orange")),
                              ("dsa380", "DSA 380 three-mass", dict(color="tab:green"))):
        data = result["response"][f"{key}_receptance_m_per_N"]
        curves.append((np.array(data["real"]) + 1j * np.array(data["imag"]), label, style))
    fit = ChainModel("fit", tuple(result["two_mass_fit"]["masses_kg"]),
                     tuple(result["two_mass_fit"]["stiffnesses_N_per_m"]),
                     tuple(result["two_mass_fit"]["dampings_Ns_per_m"]))
    points = np.array(result["two_mass_fit"]["fit_frequencies_Hz"])
    figure = _new_figure(12.0, 9.5)
    grid = figure.add_gridspec(3, 2, height_ratios=[1.3, 0.8, 1.3])
    magnitude, apparent = figure.add_subplot(grid[0, 0]), figure.add_subplot(grid[0, 1])
    phase = figure.add_subplot(grid[1, 0], sharex=magnitude)
    for h, label, style in curves:
        magnitude.semilogy(f, 1e3 * np.abs(h), label=label, linewidth=1.2, **style)
        phase.plot(f, np.degrees(np.angle(h)), linewidth=1.2, **style)
        apparent.semilogy(f, np.abs(1.0 / ((2 * np.pi * f) ** 2 * h)), label=label, linewidth=1.2, **style)
    magnitude.semilogy(points, 1e3 * np.abs(fit.receptance_m_per_N(points)), linestyle="none", marker="o",
                       markersize=3.5, markerfacecolor="none", color="black", label="two-mass fit at its fit points")
    magnitude.set_ylim(1e-3, 1e2)
    magnitude.set_ylabel("|receptance| [mm/N]")
    magnitude.set_title(f"Head receptance at {result['working_height_m']:g} m (head displacement / head force)")
    magnitude.legend(fontsize="x-small", loc="upper right")
    phase.set_ylabel("phase [°]")
    phase.set_yticks([-180, -90, 0])
    phase.set_xlabel("frequency [Hz]")
    apparent.set_ylim(0.3, 1e3)
    apparent.set_ylabel("|apparent mass| = |force / acceleration| [kg]")
    apparent.set_xlabel("frequency [Hz]")
    apparent.set_title("Apparent mass of the head")
    apparent.legend(fontsize="x-small", loc="upper right")
    for axes in (magnitude, phase, apparent):
        axes.set_xlim(0.0, 20.0)
        axes.grid(True, color="0.9", which="both")
    table = figure.add_subplot(grid[1, 1])
    table.axis("off")
    rows = [("model", "natural frequencies [Hz]")]
    rows.append(("multibody, sliding", ", ".join(f"{m['frequency_Hz']:.2f}" for m in result["modes"]["sliding"])))
    rows.append(("multibody, stuck", f"{result['modes']['stuck'][0]['frequency_Hz']:.2f}"))
    for key, label in (("en50318", "EN 50318"), ("dsa380", "DSA 380")):
        rows.append((label, ", ".join(f"{fn:.2f}" for fn in result[key]["natural_frequencies_Hz"])))
    shown = table.table(cellText=rows, loc="center", cellLoc="left")
    shown.scale(1.0, 1.4)
    _, shapes = linear.modes(pantograph)
    for column, (mode, shape) in enumerate(zip(result["modes"]["sliding"], shapes.T)):
        _mode_panel(figure.add_subplot(grid[2, column]), pantograph, shape, mode["frequency_Hz"],
                    f"multibody mode {column + 1}")
    figure.suptitle("The multibody pantograph's head: frequency response and modes, against lumped models")
    _save(figure, "--out-dir", path)


# ---------------------------------------------------------------- the commands (parsing in pantocat.cli)

def run_draw(args) -> None:
    check_output_file("--out", args.out, ".png")
    p = multibody_parameters(args.set)
    build(p)                    # refuses a geometry that cannot close or reach the working range, by name
    track = draw_linkage(p, args.out)
    print(f"head pitch within ±{track['max_abs_head_pitch_deg']:.3f}° over {track['working_height_m'][0]:.1f}–"
          f"{track['working_height_m'][-1]:.1f} m; contact strip within "
          f"{track['max_track_deviation_from_vertical_mm']:.2f} mm of the vertical through its nominal position "
          f"(spread {track['track_x_spread_mm']:.2f} mm)")
    print(f"linkage drawn in {args.out}")


def run_characteristic(args) -> None:
    check_output_file("--out", args.out, ".png")
    if args.csv is not None:
        check_output_file("--csv", args.csv, ".csv")
    pantograph = build(multibody_parameters(args.set))
    sweep = static_characteristic_sweep(pantograph)
    nominal = branches_at(sweep, pantograph.parameters["drive.nominal_working_height_m"])
    plot_characteristic(sweep, nominal, args.out)
    if args.csv is not None:
        write_characteristic_csv(sweep, args.csv)
    print(f"static contact force at {nominal['working_height_m']:g} m: {nominal['frictionless_N']:.2f} N without "
          f"friction; slow sweep raising {nominal['raising_N']:.2f} N, lowering {nominal['lowering_N']:.2f} N "
          f"(width {nominal['width_N']:.2f} N, friction bounds {nominal['predicted_width_N']:.2f} N)")
    print(f"characteristic in {args.out}" + (f", {args.csv}" if args.csv is not None else ""))


def run_identify(args) -> None:
    if args.json is not None:
        check_output_file("--json", args.json, ".json")
    if args.out_dir is not None:
        check_output_dir("--out-dir", args.out_dir)
    pantograph = build(multibody_parameters(args.set))
    result = identify(pantograph)
    print(format_identify_summary(result))
    print(format_identify_table(result))
    if args.json is not None:
        _write_text("--json", args.json, json.dumps(result, indent=1) + "\n")
    if args.out_dir is not None:
        plot_identify(result, pantograph, args.out_dir / IDENTIFY_FIGURE)
        print(f"figure in {args.out_dir / IDENTIFY_FIGURE}")
