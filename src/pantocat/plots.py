"""Figures of a run: contact force along the track and uplift at the supports.

Figures are drawn on matplotlib's Agg canvas directly, not through pyplot, so
plotting works without a display and leaves no global figure state behind.

>>> import tempfile, pathlib
>>> import numpy as np, pandas as pd
>>> from types import SimpleNamespace
>>> t = np.arange(0.0, 4.0, 1e-3)
>>> history = pd.DataFrame({"time": t, "position_m": 60.0 * t, "contact_force_N": 115.0 + 0 * t})
>>> for k in range(5):
...     history[f"uplift_support_{k}_m"] = 0.0 * t
>>> run = SimpleNamespace(history=history, time_step_s=1e-3, n_spans=4, span_length_m=60.0,
...                       support_positions_m=60.0 * np.arange(5))
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> plot_contact_force(run, folder / "force.png", speed=250)
>>> plot_support_uplift(run, folder / "uplift.png")
>>> sorted(p.name for p in folder.iterdir())
['force.png', 'uplift.png']
"""
from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .en50318 import CUTOFF_HZ, analysed_section, lowpass, supports_in_section
from .standalone import support_column

_SECTION_COLOUR = "#f2d98c"


def new_figure(figsize=(10, 4.5)) -> Figure:
    """A figure on its own Agg canvas (no pyplot state)."""
    figure = Figure(figsize=figsize, dpi=120, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _mark_supports(axes, result) -> None:
    for x in result.support_positions_m:
        axes.axvline(x, color="0.75", linewidth=0.6, zorder=0)


def plot_contact_force(result, path, speed) -> None:
    """Raw and 20 Hz-filtered contact force against the pantograph's position, analysed section shaded."""
    history = result.history
    x = history["position_m"].to_numpy()
    raw = history["contact_force_N"].to_numpy()
    x0, x1 = analysed_section(result.n_spans, result.span_length_m)

    figure = new_figure()
    axes = figure.add_subplot()
    axes.axvspan(x0, x1, color=_SECTION_COLOUR, alpha=0.5, zorder=0,
                 label=f"analysed section {x0:g}–{x1:g} m")
    _mark_supports(axes, result)
    axes.plot(x, raw, color="0.55", linewidth=0.5, label="raw")
    # Shorter than one period of the cut-off, a record has no meaningful low-pass (and is too
    # short for the forward-backward filter's padding).
    if raw.size * result.time_step_s * CUTOFF_HZ > 1.0:
        axes.plot(x, lowpass(raw, result.time_step_s), color="tab:blue", linewidth=1.2,
                  label=f"low-pass {CUTOFF_HZ:g} Hz")
    axes.axhline(0.0, color="black", linewidth=0.6)
    axes.set_xlim(x[0], x[-1])
    axes.set_xlabel("pantograph position along the track [m] (grey lines: supports)")
    axes.set_ylabel("contact force [N]")
    axes.set_title(f"Contact force at {speed:g} km/h")
    axes.legend(loc="upper right", fontsize="small")
    figure.savefig(Path(path))


def plot_support_uplift(result, path) -> None:
    """Uplift of the contact wire at the supports' steady arms [mm], relative to the static shape.

    Left, against the pantograph's position: the supports of the analysed section (the
    standard's statistic), each with its own position marked in its colour. Right: every
    support's maximum uplift over the run, the analysed ones in colour, so that the
    supports outside the section (which the pantograph passes entering or leaving the
    line) are there to compare without eleven overlapping lines.
    """
    history = result.history
    x = history["position_m"].to_numpy()
    x0, x1 = analysed_section(result.n_spans, result.span_length_m)
    analysed = supports_in_section(result)
    colours = {k: f"C{i}" for i, k in enumerate(analysed)}

    figure = new_figure(figsize=(11, 4.5))
    along, maxima = figure.subplots(1, 2, width_ratios=(3, 1))
    along.axvspan(x0, x1, color=_SECTION_COLOUR, alpha=0.5, zorder=0, label=f"analysed section {x0:g}–{x1:g} m")
    _mark_supports(along, result)
    for k in analysed:
        support_x = result.support_positions_m[k]
        along.axvline(support_x, color=colours[k], linewidth=1.0, linestyle="--", zorder=1)
        along.plot(x, 1e3 * history[support_column(k)].to_numpy(), color=colours[k], linewidth=1.2,
                   label=f"support at {support_x:g} m")
    along.axhline(0.0, color="black", linewidth=0.6)
    along.set_xlim(x[0], x[-1])
    along.set_xlabel("pantograph position along the track [m] (dashed: the support's own position)")
    along.set_ylabel("uplift at the steady arm [mm]")
    along.set_title("Supports of the analysed section")
    along.legend(loc="upper left", fontsize="small")

    peaks = [1e3 * float(history[support_column(k)].max()) for k in range(len(result.support_positions_m))]
    maxima.axvspan(x0, x1, color=_SECTION_COLOUR, alpha=0.5, zorder=0)
    maxima.vlines(result.support_positions_m, 0.0, peaks, color="0.6", linewidth=2.0)
    maxima.vlines(result.support_positions_m[analysed], 0.0, [peaks[k] for k in analysed],
                  color=[colours[k] for k in analysed], linewidth=3.0)
    maxima.plot(result.support_positions_m, peaks, linestyle="none", marker="o", color="0.4", markersize=4)
    maxima.axhline(0.0, color="black", linewidth=0.6)
    maxima.set_xlabel("support position [m]")
    maxima.set_ylabel("maximum uplift [mm]")
    maxima.set_title("Every support: maximum")
    figure.suptitle("Contact-wire uplift at the supports, relative to the static shape")
    figure.savefig(Path(path))
