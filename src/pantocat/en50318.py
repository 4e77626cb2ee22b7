"""EN 50318:2002 evaluation of a pantograph–catenary run: statistics and acceptance ranges.

The rules of EN 50318:2002: statistics over the two central spans
only; the contact force low-pass filtered at 20 Hz (zero phase) before the
mean, standard deviation and actual extremes; contact loss counted on the raw
force; the uplift at the steady arms of the supports in the analysed section.

>>> sorted(RANGES)
[250, 300]
>>> RANGES[250]["std_N"]
(26.0, 31.0)
>>> analysed_section(10, 60.0)
(240.0, 360.0)
>>> check({"mean_N": 118.0}, speed_kmh=250)
{'mean_N': True}
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

CUTOFF_HZ = 20.0
FILTER_ORDER = 4

# (lo, hi) per quantity, both ends accepted; the contact-loss range (0, 0) means "none at all".
RANGES: dict[int, dict[str, tuple[float, float]]] = {
    250: {
        "mean_N": (110.0, 120.0),
        "std_N": (26.0, 31.0),
        "stat_max_N": (190.0, 210.0),
        "stat_min_N": (20.0, 40.0),
        "max_N": (175.0, 210.0),
        "min_N": (50.0, 75.0),
        "uplift_support_max_mm": (48.0, 55.0),
        "contact_loss_percent": (0.0, 0.0),
    },
    300: {
        "mean_N": (110.0, 120.0),
        "std_N": (32.0, 40.0),
        "stat_max_N": (210.0, 230.0),
        "stat_min_N": (-5.0, 20.0),
        "max_N": (190.0, 225.0),
        "min_N": (30.0, 55.0),
        "uplift_support_max_mm": (55.0, 65.0),
        "contact_loss_percent": (0.0, 0.0),
    },
}

QUANTITIES = tuple(RANGES[250])


def ranges_for(speed_kmh: float) -> dict[str, tuple[float, float]] | None:
    """The acceptance ranges at ``speed_kmh``, or None where the standard gives none.

    >>> ranges_for(300.0)["min_N"]
    (30.0, 55.0)
    >>> ranges_for(275) is None
    True
    """
    nearest = round(speed_kmh)
    if abs(speed_kmh - nearest) > 1e-9:
        return None
    return RANGES.get(nearest)


def lowpass(force, time_step_s: float, cutoff_hz: float = CUTOFF_HZ) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order 4, run forwards and backwards) of a sampled signal.

    Filter the whole record and cut the analysed section afterwards, so the
    filter's start-up transients fall outside the section.

    >>> t = np.arange(0.0, 2.0, 1e-3)
    >>> smooth = lowpass(100.0 + 10.0 * np.sin(2 * np.pi * 50.0 * t), 1e-3)
    >>> bool(np.allclose(smooth[500:-500], 100.0, atol=0.1))
    True
    """
    sampling_hz = 1.0 / time_step_s
    if not 0.0 < cutoff_hz < sampling_hz / 2.0:
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie between 0 and the Nyquist frequency "
                         f"{sampling_hz / 2.0:g} Hz of a {time_step_s} s time step")
    from scipy import signal  # (here: its import takes 0.4-1.4 s, which `pantocat run` would pay before stepping)

    sos = signal.butter(FILTER_ORDER, cutoff_hz, btype="lowpass", fs=sampling_hz, output="sos")
    return signal.sosfiltfilt(sos, np.asarray(force, dtype=float))


# Positions within this of an end of the analysed section count as inside (both ends are):
# far below a sample's spacing (0.07–0.08 m at 1 ms), far above round-off.
SECTION_SLACK_M = 1e-6


def analysed_section(n_spans: int, span_length: float) -> tuple[float, float]:
    """Track positions (x0, x1) of the two central spans, x = 0 at the first support.

    With an odd number of spans no pair is exactly central; the pair further
    from the start is taken, since the pantograph's start transient is the
    larger boundary effect.

    >>> analysed_section(4, 60.0)
    (60.0, 180.0)
    >>> analysed_section(5, 60.0)
    (120.0, 240.0)
    """
    if n_spans < 2:
        raise ValueError(f"the analysed section needs two spans; the catenary has {n_spans}")
    first = (n_spans - 1) // 2
    return first * span_length, (first + 2) * span_length


def supports_in_section(result) -> list[int]:
    """Indices of the supports lying in the analysed section, both ends included.

    >>> from types import SimpleNamespace
    >>> supports_in_section(SimpleNamespace(n_spans=10, span_length_m=60.0,
    ...                                     support_positions_m=60.0 * np.arange(11)))
    [4, 5, 6]
    """
    x0, x1 = analysed_section(result.n_spans, result.span_length_m)
    return [k for k, x in enumerate(result.support_positions_m) if x0 - SECTION_SLACK_M <= x <= x1 + SECTION_SLACK_M]


def statistics(result) -> dict[str, float]:
    """The eight EN 50318 quantities of a run (a ``pantocat.standalone.RunResult``).

    >>> import pandas as pd
    >>> from types import SimpleNamespace
    >>> t = np.arange(0.0, 4.0, 1e-3)
    >>> history = pd.DataFrame({"time": t, "position_m": 60.0 * t, "contact_force_N": np.full(t.size, 115.0)})
    >>> for k in range(5):
    ...     history[f"uplift_support_{k}_m"] = 0.001 * k * np.ones(t.size)
    >>> run = SimpleNamespace(history=history, time_step_s=1e-3, n_spans=4, span_length_m=60.0,
    ...                       support_positions_m=60.0 * np.arange(5))
    >>> stats = statistics(run)
    >>> round(stats["mean_N"], 6), round(stats["std_N"], 6), stats["uplift_support_max_mm"]
    (115.0, 0.0, 3.0)
    """
    history = result.history
    inside = _inside_section(result)
    raw = history["contact_force_N"].to_numpy()
    filtered = lowpass(raw, result.time_step_s)[inside]
    mean = float(filtered.mean())
    std = float(filtered.std(ddof=0))
    uplift_m = max(float(history[f"uplift_support_{k}_m"].max()) for k in supports_in_section(result))
    return {
        "mean_N": mean,
        "std_N": std,
        "stat_max_N": mean + 3.0 * std,
        "stat_min_N": mean - 3.0 * std,
        "max_N": float(filtered.max()),
        "min_N": float(filtered.min()),
        "uplift_support_max_mm": 1e3 * uplift_m,
        "contact_loss_percent": 100.0 * float(np.mean(raw[inside] <= 0.0)),
    }


# Further statistics of the contact force over the analysed section, beyond the standard's eight
# (studies compare them; EN 50318:2002 gives them no acceptance range).
FURTHER_QUANTITIES = ("peak_to_peak_N", "contact_loss_count", "contact_loss_longest_s")


def contact_losses(raw_force, time_step_s: float) -> tuple[int, float]:
    """The number of contact losses in a raw (unfiltered) force series and the longest one [s].

    A loss is a run of consecutive samples with a raw force of zero (or below): each sample
    stands for one time step. Counted on the raw force only: the 20 Hz filter's overshoot
    can take a filtered force below zero while the pantograph never left the wire.

    >>> contact_losses([100.0, 0.0, 0.0, 50.0, 0.0, 80.0, 0.0], 1e-3)
    (3, 0.002)
    >>> contact_losses([120.0, 110.0], 1e-3)
    (0, 0.0)
    """
    lost = np.asarray(raw_force, dtype=float) <= 0.0
    edges = np.diff(np.concatenate(([0], lost.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    longest = int((ends - starts).max()) if starts.size else 0
    return int(starts.size), longest * time_step_s


def further_statistics(result) -> dict[str, float]:
    """FURTHER_QUANTITIES of a run (as :func:`statistics` takes it): the filtered force's
    peak-to-peak over the analysed section, and the contact losses of the raw force there.

    >>> import pandas as pd
    >>> from types import SimpleNamespace
    >>> t = np.arange(0.0, 4.0, 1e-3)
    >>> force = np.full(t.size, 115.0)
    >>> force[2000:2004] = 0.0  # 4 ms lost at x = 120 m, inside the analysed 60-180 m
    >>> history = pd.DataFrame({"time": t, "position_m": 60.0 * t, "contact_force_N": force})
    >>> run = SimpleNamespace(history=history, time_step_s=1e-3, n_spans=4, span_length_m=60.0)
    >>> further = further_statistics(run)
    >>> further["contact_loss_count"], round(further["contact_loss_longest_s"], 6)
    (1, 0.004)
    """
    inside = _inside_section(result)
    raw = result.history["contact_force_N"].to_numpy()
    filtered = lowpass(raw, result.time_step_s)[inside]
    count, longest_s = contact_losses(raw[inside], result.time_step_s)
    return {"peak_to_peak_N": float(filtered.max() - filtered.min()),
            "contact_loss_count": count, "contact_loss_longest_s": longest_s}


def _inside_section(result) -> np.ndarray:
    """Which samples of the run's history lie in the analysed section (both ends included)."""
    x0, x1 = analysed_section(result.n_spans, result.span_length_m)
    position = result.history["position_m"].to_numpy()
    # (positions are x0 + v·t in one solver and summed steps in another)
    inside = (position >= x0 - SECTION_SLACK_M) & (position <= x1 + SECTION_SLACK_M)
    if not inside.any():
        raise ValueError(f"the run has no samples in the analysed section {x0:g}–{x1:g} m")
    return inside


def check(stats: Mapping[str, float], speed_kmh: float) -> dict[str, bool] | None:
    """Which quantities lie in their accepted range (ends included) at ``speed_kmh``.

    Returns None, no verdicts at all, at a speed for which EN 50318:2002 gives
    no ranges (it gives them at 250 and 300 km/h only).

    >>> check({"std_N": 33.0, "contact_loss_percent": 0.0}, 250)
    {'std_N': False, 'contact_loss_percent': True}
    >>> check({"std_N": 33.0}, 200) is None
    True
    >>> check({"peak_to_peak_N": 80.0}, 250)  # a quantity the standard gives no range for
    {}
    """
    ranges = ranges_for(speed_kmh)
    if ranges is None:
        return None
    return {key: bool(ranges[key][0] <= value <= ranges[key][1]) for key, value in stats.items() if key in ranges}


def verdicts(result, speed_kmh: float) -> dict:
    """EN 50318 statistics of a run (standalone or co-simulated), its ranges and the checks,
    and the further statistics (FURTHER_QUANTITIES, no ranges)."""
    stats = statistics(result)
    ranges = ranges_for(speed_kmh)
    checks = check(stats, speed_kmh)
    return {
        "statistics": stats,
        "further_statistics": further_statistics(result),
        "ranges": None if ranges is None else {key: list(bounds) for key, bounds in ranges.items()},
        "checks": checks,
        "pass": None if checks is None else all(checks.values()),
    }
