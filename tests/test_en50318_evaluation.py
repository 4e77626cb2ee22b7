"""EN 50318 evaluation and the validation report, on synthetic signals with known answers."""
import doctest
import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

import pantocat.en50318
import pantocat.plots
import pantocat.validation
from pantocat.en50318 import RANGES, analysed_section, check, lowpass, statistics, supports_in_section
from pantocat.validation import format_table, validate_en50318

TIME_STEP_S = 1e-3
SPEED_M_PER_S = 60.0  # one 60 m span per second


def synthetic_run(force_N, n_spans=4, span_length_m=60.0, support_uplift_m=None):
    """A RunResult-like object: the pantograph at 60 m/s from x = 0 to the last support."""
    n_samples = int(round(n_spans * span_length_m / SPEED_M_PER_S / TIME_STEP_S)) + 1
    time = TIME_STEP_S * np.arange(n_samples)
    force = force_N(time) if callable(force_N) else np.asarray(force_N, dtype=float)
    history = pd.DataFrame({"time": time, "position_m": SPEED_M_PER_S * time, "contact_force_N": force})
    for k in range(n_spans + 1):
        uplift = np.zeros(n_samples) if support_uplift_m is None else support_uplift_m(k, time)
        history[f"uplift_support_{k}_m"] = uplift
    return SimpleNamespace(history=history, time_step_s=TIME_STEP_S, n_spans=n_spans,
                           span_length_m=span_length_m, support_positions_m=span_length_m * np.arange(n_spans + 1),
                           wall_time_s=0.5, simulated_time_s=float(time[-1]))


def test_ranges_are_the_table_of_the_standard():
    assert RANGES == {
        250: {"mean_N": (110, 120), "std_N": (26, 31), "stat_max_N": (190, 210), "stat_min_N": (20, 40),
              "max_N": (175, 210), "min_N": (50, 75), "uplift_support_max_mm": (48, 55),
              "contact_loss_percent": (0, 0)},
        300: {"mean_N": (110, 120), "std_N": (32, 40), "stat_max_N": (210, 230), "stat_min_N": (-5, 20),
              "max_N": (190, 225), "min_N": (30, 55), "uplift_support_max_mm": (55, 65),
              "contact_loss_percent": (0, 0)},
    }


def amplitude_after_filter(frequency_hz):
    t = TIME_STEP_S * np.arange(4000)
    filtered = lowpass(np.sin(2 * np.pi * frequency_hz * t), TIME_STEP_S)
    return np.abs(filtered[1000:-1000]).max()


def test_lowpass_removes_a_sine_above_20_hz_and_keeps_the_mean():
    t = TIME_STEP_S * np.arange(4000)
    filtered = lowpass(115.0 + 30.0 * np.sin(2 * np.pi * 60.0 * t), TIME_STEP_S)
    assert np.abs(filtered[500:-500] - 115.0).max() < 0.05


def test_lowpass_passes_a_slow_sine_without_phase_shift():
    t = TIME_STEP_S * np.arange(4000)
    slow = 115.0 + 30.0 * np.sin(2 * np.pi * 3.0 * t)
    assert np.abs(lowpass(slow, TIME_STEP_S) - slow)[500:-500].max() < 0.05


def test_lowpass_is_a_fourth_order_butterworth_at_20_hz_run_both_ways():
    # Forwards and backwards squares the Butterworth gain 1 / sqrt(1 + (f / fc)^8).
    assert amplitude_after_filter(20.0) == pytest.approx(0.5, rel=0.02)
    assert amplitude_after_filter(40.0) == pytest.approx(1.0 / (1.0 + 2.0 ** 8), rel=0.05)


def test_lowpass_refuses_a_cutoff_beyond_nyquist():
    assert lowpass(np.zeros(100), time_step_s=0.02).shape == (100,)  # Nyquist 25 Hz: 20 Hz is fine
    with pytest.raises(ValueError, match="Nyquist"):
        lowpass(np.zeros(100), time_step_s=0.03)


@pytest.mark.parametrize("n_spans, expected", [(10, (240.0, 360.0)), (4, (60.0, 180.0)), (2, (0.0, 120.0)),
                                               (5, (120.0, 240.0))])
def test_analysed_section_is_the_two_central_spans(n_spans, expected):
    assert analysed_section(n_spans, 60.0) == expected


def test_analysed_section_needs_two_spans():
    with pytest.raises(ValueError, match="two spans"):
        analysed_section(1, 60.0)


def test_supports_in_section_include_both_ends():
    run = SimpleNamespace(n_spans=10, span_length_m=60.0, support_positions_m=60.0 * np.arange(11))
    assert supports_in_section(run) == [4, 5, 6]


def test_statistics_of_a_slow_sine_with_fast_noise():
    # Section 60-180 m is t = 1..3 s: four whole periods of the 2 Hz sine; the 90 Hz part must be filtered out.
    run = synthetic_run(lambda t: 115.0 + 20.0 * np.sin(2 * np.pi * 2.0 * t) + 40.0 * np.sin(2 * np.pi * 90.0 * t))
    stats = statistics(run)
    std = 20.0 / np.sqrt(2.0)
    assert set(stats) == set(RANGES[250])
    assert stats["mean_N"] == pytest.approx(115.0, abs=0.05)
    assert stats["std_N"] == pytest.approx(std, abs=0.05)
    assert stats["stat_max_N"] == pytest.approx(stats["mean_N"] + 3 * stats["std_N"])
    assert stats["stat_min_N"] == pytest.approx(stats["mean_N"] - 3 * stats["std_N"])
    assert stats["max_N"] == pytest.approx(135.0, abs=0.1)
    assert stats["min_N"] == pytest.approx(95.0, abs=0.1)
    assert stats["contact_loss_percent"] == 0.0


def test_statistics_use_only_the_section():
    # A 1000 N plateau outside the section, far enough from it that the filter does not carry it in.
    run = synthetic_run(lambda t: np.where(t < 0.5, 1000.0, 115.0))
    stats = statistics(run)
    assert stats["mean_N"] == pytest.approx(115.0, abs=1e-3)
    assert stats["max_N"] == pytest.approx(115.0, abs=1e-3)


def test_std_is_the_population_standard_deviation():
    # Square wave 100/130 N switching every half span: population sigma 15 N exactly; filtering rounds its edges.
    run = synthetic_run(lambda t: np.where(np.floor(t * 2.0) % 2 == 0, 100.0, 130.0))
    section = run.history["position_m"].between(60.0, 180.0)
    filtered = lowpass(run.history["contact_force_N"], TIME_STEP_S)[section.to_numpy()]
    assert statistics(run)["std_N"] == pytest.approx(filtered.std(ddof=0), rel=1e-12)


def test_contact_loss_counts_raw_zero_force_in_the_section_only():
    def force(t):
        f = np.full(t.size, 115.0)
        f[(t >= 1.0) & (t < 1.5)] = 0.0     # in the section: 500 of its 2001 samples
        f[(t >= 1.5) & (t < 1.6)] = -1e-12  # no contact either: 100 more samples
        f[t < 0.5] = 0.0                    # outside the section: must not count
        return f
    stats = statistics(synthetic_run(force))
    assert stats["contact_loss_percent"] == pytest.approx(100.0 * 600 / 2001)


def test_uplift_at_support_is_the_largest_at_the_supports_in_the_section():
    peaks_m = {0: 0.090, 1: 0.040, 2: 0.052, 3: 0.045, 4: 0.080}

    def uplift(k, t):
        # Support 3 peaks after the pantograph has left the section: still counts ("over the whole run").
        return peaks_m[k] * np.exp(-((t - (3.5 if k == 3 else k)) / 0.05) ** 2)
    stats = statistics(synthetic_run(lambda t: 115.0 + 0 * t, support_uplift_m=uplift))
    assert stats["uplift_support_max_mm"] == pytest.approx(52.0)


def test_check_accepts_both_ends_and_rejects_beyond():
    assert check({"std_N": 26.0, "mean_N": 120.0}, 250) == {"std_N": True, "mean_N": True}
    assert check({"std_N": 25.99, "mean_N": 120.01}, 250) == {"std_N": False, "mean_N": False}
    assert check({"std_N": 26.0}, 300) == {"std_N": False}
    assert check({"stat_min_N": -5.0}, 300.0) == {"stat_min_N": True}


def test_check_requires_no_contact_loss_at_all():
    assert check({"contact_loss_percent": 0.0}, 250) == {"contact_loss_percent": True}
    assert check({"contact_loss_percent": 0.01}, 250) == {"contact_loss_percent": False}


@pytest.mark.parametrize("speed", [200, 275.0, 250.5])
def test_check_gives_no_verdict_at_other_speeds(speed):
    assert check({"mean_N": 115.0}, speed) is None


def passing_force(t):
    """A force whose statistics pass at 250 km/h (mean 117 N, sigma 29 N, 64-180 N) but not at 300 km/h.

    A 2 Hz sine with a pulse up at each crest and a smaller one down at each trough: skewed like a real
    contact force, so the actual maximum lies near the statistical one while the minimum stays high.
    """
    crest = np.exp(-((np.mod(t, 0.5) - 0.125) / 0.03) ** 2)
    trough = np.exp(-((np.mod(t, 0.5) - 0.375) / 0.03) ** 2)
    return 115.0 + 26.0 * np.sin(2 * np.pi * 2.0 * t) + 40.0 * crest - 25.0 * trough


def support_uplift_50mm(k, t):
    """Each support lifts by 50 mm as the pantograph passes it (at t = k s)."""
    return 0.050 * np.exp(-((t - k) / 0.05) ** 2)


def test_validation_report_has_the_agreed_json_shape(monkeypatch):
    monkeypatch.setattr(pantocat.validation, "simulate", lambda cat, pan, progress=False: synthetic_run(
        passing_force, support_uplift_m=support_uplift_50mm))
    report = validate_en50318({}, _PantographStub(), [250, 300, 200])
    json.dumps(report)  # plain JSON types only
    assert set(report) == {"case", "runs", "pass", "complete", "reason"}
    assert report["complete"] is True and report["reason"] is None
    assert report["case"] == "EN 50318:2002"
    assert [run["speed_kmh"] for run in report["runs"]] == [250.0, 300.0, 200.0]
    for run in report["runs"]:
        assert set(run) == {"speed_kmh", "via", "wall_time_s", "simulated_time_s", "statistics", "ranges",
                            "checks", "pass"}
        assert run["via"] == "standalone"
        assert set(run["statistics"]) == set(RANGES[250])
        assert all(isinstance(v, float) for v in run["statistics"].values())
    at_250, at_300, at_200 = report["runs"]
    assert at_250["ranges"] == {key: list(bounds) for key, bounds in RANGES[250].items()}
    assert at_250["pass"] is True and all(at_250["checks"].values())
    assert at_300["pass"] is False and at_300["checks"]["std_N"] is False
    assert at_200["ranges"] is None and at_200["checks"] is None and at_200["pass"] is None
    assert report["pass"] is False


def test_validation_passes_when_every_judged_run_passes(monkeypatch):
    monkeypatch.setattr(pantocat.validation, "simulate", lambda cat, pan, progress=False: synthetic_run(
        passing_force, support_uplift_m=support_uplift_50mm))
    assert validate_en50318({}, _PantographStub(), [250, 200])["pass"] is True
    assert validate_en50318({}, _PantographStub(), [200])["pass"] is None


class _PantographStub:
    """Stands for the pantograph's ParameterSet: the overrides become the parameters the run sees."""

    def with_overrides(self, overrides):
        return dict(overrides)


def test_validation_passes_the_speed_as_a_pantograph_parameter(monkeypatch):
    asked = []

    def simulate(cat, pan, progress=False):
        asked.append(pan["run.speed_kmh"])
        return synthetic_run(passing_force)
    monkeypatch.setattr(pantocat.validation, "simulate", simulate)
    validate_en50318({}, _PantographStub(), [250, 300])
    assert asked == [250.0, 300.0]


def test_validation_writes_each_csv_before_the_next_run_and_keeps_it_on_ctrl_c(monkeypatch, tmp_path):
    def simulate(cat, pan, progress=False):
        if pan["run.speed_kmh"] == 300.0:
            assert (tmp_path / "en50318_250kmh.csv").is_file()
            raise KeyboardInterrupt
        return synthetic_run(passing_force)
    monkeypatch.setattr(pantocat.validation, "simulate", simulate)
    with pytest.raises(KeyboardInterrupt) as interrupted:
        validate_en50318({}, _PantographStub(), [250, 300], out_dir=tmp_path)
    report = interrupted.value.report
    assert len(report["runs"]) == 1 and report["complete"] is False and "1 of 2" in report["reason"]
    history = pd.read_csv(tmp_path / "en50318_250kmh.csv")
    assert history.columns[0] == "time"
    assert len(history) == 4 * 1000 + 1
    files = ["en50318_250kmh.csv", "en50318_250kmh_contact_force.png", "en50318_250kmh_support_uplift.png",
             "summary.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == files
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "interrupted" and sorted(summary["files"]) == files
    assert summary["report"]["runs"] == report["runs"]


def test_format_table_shows_value_range_and_verdict_per_quantity(monkeypatch):
    monkeypatch.setattr(pantocat.validation, "simulate", lambda cat, pan, progress=False: synthetic_run(passing_force))
    report = validate_en50318({}, _PantographStub(), [250, 300])
    lines = format_table(report).splitlines()
    std_250 = next(line for line in lines if line.strip().startswith("standard deviation"))
    assert f"{report['runs'][0]['statistics']['std_N']:.2f}" in std_250
    assert "26 to 31" in std_250 and std_250.endswith("PASS")
    uplift_250 = next(line for line in lines if line.strip().startswith("max uplift"))
    assert uplift_250.endswith("FAIL")  # no uplift in this synthetic run
    assert "EN 50318:2002 at 250 km/h: FAIL" in lines and "EN 50318:2002 at 300 km/h: FAIL" in lines
    assert lines[-1] == "overall: FAIL"


@pytest.mark.parametrize("module", [pantocat.en50318, pantocat.validation, pantocat.plots])
def test_docstring_examples(module):
    failures, tried = doctest.testmod(module)
    assert tried > 0 and failures == 0


def test_a_small_positive_force_is_contact_and_only_zero_or_less_is_loss():
    def force(t):
        f = np.full(t.size, 115.0)
        f[(t >= 1.0) & (t < 1.5)] = 0.5    # touching lightly: contact
        f[(t >= 2.0) & (t < 2.1)] = 0.0    # no contact: 100 samples of the section's 2001
        return f
    assert statistics(synthetic_run(force))["contact_loss_percent"] == pytest.approx(100.0 * 100 / 2001)


def test_lowpass_accepts_any_cutoff_below_nyquist_and_names_it_otherwise():
    assert lowpass(np.ones(200), TIME_STEP_S, cutoff_hz=0.5) == pytest.approx(np.ones(200))
    with pytest.raises(ValueError, match="Nyquist frequency 500 Hz of a 0.001 s time step"):
        lowpass(np.ones(200), TIME_STEP_S, cutoff_hz=500.0)
    with pytest.raises(ValueError, match="between 0 and"):
        lowpass(np.ones(200), TIME_STEP_S, cutoff_hz=0.0)


def test_a_run_that_never_reaches_the_section_is_refused_naming_it():
    short = synthetic_run(lambda t: 115.0 + 0 * t)
    short.history = short.history[short.history["position_m"] < 50.0]
    with pytest.raises(ValueError, match="no samples in the analysed section 60–180 m"):
        statistics(short)
