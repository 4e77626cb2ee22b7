"""The master when slaves misbehave: NaN/Inf outputs, fmi2Error/fmi2Discard at random steps,
log messages from several instances, corrupt archives, the time grid, signals during FMI calls."""
from __future__ import annotations

import logging
import random
import shutil
import signal
import zipfile

import pytest

import master
from master import archive
from master.errors import InvalidScenarioError, MissingFileError, StepSizeError
from master_fmus import OSC_A, OSC_B, build_fmus, oscillator_ssd, rel, write_ssd

FAULTY = [("u", "input", "Real"), ("y", "output", "Real")]
LIMITER = [("u", "input", "Real"), ("y", "output", "Real")]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_fmus(tmp_path_factory.mktemp("reliability_fmus"))


def with_faulty(folder, fmus, faults: dict, *, stop=0.5, settings=None):
    """The oscillator with a PcmFaulty 'F' (``faults``: its parameters) fed by A.x, and a faultless
    one 'G' fed by F.y (so that F.y is a coupling variable)."""
    folder.mkdir(parents=True, exist_ok=True)
    values = {k: (("Integer", v) if isinstance(v, int) else ("Real", v)) for k, v in faults.items()}
    components = [
        {"name": "A", "source": rel(fmus["PcmOscillatorA"], folder), "connectors": OSC_A},
        {"name": "B", "source": rel(fmus["PcmOscillatorB"], folder), "connectors": OSC_B},
        {"name": "F", "source": rel(fmus["PcmFaulty"], folder), "connectors": FAULTY,
         "bindings": [{"values": values}] if values else []},
        {"name": "G", "source": rel(fmus["PcmFaulty"], folder), "connectors": FAULTY},
    ]
    connections = [("A.x", "B.x_in"), ("B.F", "A.F"), ("A.x", "F.u"), ("F.y", "G.u")]
    return write_ssd(folder / "faulty.ssd", components, connections,
                     settings=settings or {"stepSize": "0.01"}, stop=stop)


def test_a_nan_output_rejects_the_step_and_a_smaller_one_gets_past(fmus, tmp_path):
    clean = master.simulate(with_faulty(tmp_path / "clean", fmus, {}))
    path = with_faulty(tmp_path / "nan", fmus, {"bad_from": 0.2, "bad_until": 0.3, "bad_above_step": 0.004})
    summary = master.simulate(path)
    assert summary.complete and summary.rejected_steps > 0
    y = summary.results.column("F.y")
    assert all(value == value for value in y)  # no NaN was accepted
    assert summary.results.column("A.x")[-1] == pytest.approx(clean.results.column("A.x")[-1], abs=1e-3)


@pytest.mark.parametrize("bad_value, shown", [(0, "nan"), (1, "inf")])
def test_a_run_that_cannot_get_past_a_non_finite_output_names_component_variable_time(
        fmus, tmp_path, bad_value, shown):
    path = with_faulty(tmp_path, fmus, {"bad_from": 0.25, "bad_value": bad_value})
    with pytest.raises(StepSizeError) as info:
        master.simulate(path)
    message = str(info.value)
    assert "component 'F'" in message and "'y'" in message and shown in message
    assert "t=0.25" in message and "minimum step size" in message
    assert info.value.summary.end_time == pytest.approx(0.25)  # (the step ending at 0.24 + 0.01 < 0.25 is fine)


def test_non_finite_values_are_refused_without_rollback_too(fmus, tmp_path):
    path = with_faulty(tmp_path, fmus, {"bad_from": 0.1}, settings={"stepSize": "0.01", "algorithm": "jacobi"})
    no_state = build_fmus(tmp_path / "no_state", handle_state=False)
    path = with_faulty(tmp_path / "nostate", no_state, {"bad_from": 0.1},
                       settings={"stepSize": "0.01", "algorithm": "jacobi"})
    with pytest.raises(master.SimulationError) as info:
        master.simulate(path)
    assert "component 'F'" in str(info.value) and "'y'" in str(info.value) and "nan" in str(info.value)


def test_random_discards_are_retried_and_leave_the_result_unchanged(fmus, tmp_path):
    clean = master.simulate(with_faulty(tmp_path / "clean", fmus, {}, settings={"stepSize": "0.01",
                                                                               "algorithm": "iterated"}))
    noisy = master.simulate(with_faulty(tmp_path / "noisy", fmus, {"discard_probability": 0.2, "seed": 7},
                                        settings={"stepSize": "0.01", "algorithm": "iterated"}))
    assert noisy.complete and noisy.rejected_steps >= 5
    # the retried (halved) steps change the grid, not the answer beyond the integrator's error
    assert noisy.results.column("B.x")[-1] == pytest.approx(clean.results.column("B.x")[-1], abs=1e-4)


def test_random_fmi2_errors_are_rolled_back_and_retried(fmus, tmp_path, monkeypatch):
    """pythonfmu cannot answer fmi2Error (a Python exception becomes fmi2Fatal), so this toy FMU's
    fmi2DoStep (the library's function the master calls) is wrapped to answer fmi2Error at random
    steps, as a C FMU may."""
    path = with_faulty(tmp_path, fmus, {}, settings={"stepSize": "0.01", "algorithm": "gauss-seidel"})
    clean = master.simulate(path)
    draw = random.Random(3)
    real_init = master.fmi2.Slave.__init__
    failures = []

    def init_with_errors(self, name, *args, **kwargs):
        real_init(self, name, *args, **kwargs)
        if name != "F":
            return
        real_do_step = self._functions["fmi2DoStep"]

        def do_step(component, t, h, no_set_prior):
            if draw.random() < 0.15:
                failures.append(t.value)
                return 3  # fmi2Error
            return real_do_step(component, t, h, no_set_prior)
        self._functions["fmi2DoStep"] = do_step

    monkeypatch.setattr(master.fmi2.Slave, "__init__", init_with_errors)
    noisy = master.simulate(path)
    assert noisy.complete and noisy.rejected_steps == len(failures) >= 5
    assert noisy.results.column("B.x")[-1] == pytest.approx(clean.results.column("B.x")[-1], abs=1e-3)


def limiter_first(folder, fmus):
    """A failing limiter 'L' instantiated before the two oscillator FMUs (whose logging is on too)."""
    folder.mkdir(parents=True, exist_ok=True)
    bind = {"values": {"max_step": ("Real", 0.001), "fail_mode": ("Integer", 1)}}
    components = [
        {"name": "L", "source": rel(fmus["PcmStepLimiter"], folder), "connectors": LIMITER, "bindings": [bind]},
        {"name": "A", "source": rel(fmus["PcmOscillatorA"], folder), "connectors": OSC_A},
        {"name": "B", "source": rel(fmus["PcmOscillatorB"], folder), "connectors": OSC_B},
    ]
    return write_ssd(folder / "first.ssd", components, [("A.x", "B.x_in"), ("B.F", "A.F"), ("A.x", "L.u")],
                     settings={"stepSize": "0.01"}, stop=0.1)


def test_fmu_messages_keep_their_own_component_whatever_was_instantiated_last(fmus, tmp_path, caplog):
    """fmpy's logger proxy is process-wide: with the failing FMU instantiated first, its reason
    used to be filed under the last instance and missing from the error."""
    caplog.set_level(logging.DEBUG, logger="master.fmi2")
    with pytest.raises(master.FMUError) as info:
        master.simulate(limiter_first(tmp_path, fmus))
    assert info.value.component == "L" and "step size 0.01 > max_step 0.001" in str(info.value)
    mine = [record.getMessage() for record in caplog.records if "max_step 0.001" in record.getMessage()]
    assert mine and all(text.startswith("[L]") for text in mine)


def test_communication_points_are_start_plus_n_steps(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, settings={"stepSize": "0.01"}, stop=1.0)
    times = master.simulate(path).results.column("time")
    assert times == [0.01 * n for n in range(101)]


def corrupt_one_entry(source, target, entry_suffix):
    """A copy of the ZIP ``source`` with one byte of the data of the entry ending in ``entry_suffix`` flipped."""
    shutil.copy(source, target)
    with zipfile.ZipFile(target) as zf:
        info = next(i for i in zf.infolist() if i.filename.endswith(entry_suffix) and i.compress_size > 16)
    data = bytearray(target.read_bytes())
    # local header: 30 bytes + name + extra, then the data
    name_length = int.from_bytes(data[info.header_offset + 26:info.header_offset + 28], "little")
    extra_length = int.from_bytes(data[info.header_offset + 28:info.header_offset + 30], "little")
    at = info.header_offset + 30 + name_length + extra_length + info.compress_size // 2
    data[at] ^= 0xFF
    target.write_bytes(bytes(data))
    return target


def test_an_fmu_with_a_corrupt_entry_is_refused_naming_it(fmus, tmp_path):
    broken = corrupt_one_entry(fmus["PcmOscillatorA"], tmp_path / "PcmOscillatorA.fmu", ".py")
    path = oscillator_ssd(tmp_path, {**fmus, "PcmOscillatorA": broken}, settings={"stepSize": "0.01"})
    with pytest.raises(InvalidScenarioError) as info:
        master.read_scenario(path)
    assert "PcmOscillatorA.fmu" in str(info.value) and "corrupt archive: entry '" in str(info.value)


def test_an_ssp_with_a_corrupt_entry_is_refused_naming_it(fmus, tmp_path):
    folder = tmp_path / "packed"
    folder.mkdir()
    for name in ("PcmOscillatorA", "PcmOscillatorB"):
        shutil.copy(fmus[name], folder / f"{name}.fmu")
    oscillator_ssd(folder, {n: folder / f"{n}.fmu" for n in ("PcmOscillatorA", "PcmOscillatorB")},
                   name="SystemStructure.ssd")
    good = archive.pack(folder / "SystemStructure.ssd", tmp_path / "good.ssp")
    with master.read_scenario(good):
        pass
    broken = corrupt_one_entry(good, tmp_path / "broken.ssp", "SystemStructure.ssd")
    with pytest.raises(InvalidScenarioError) as info:
        master.read_scenario(broken)
    assert "broken.ssp" in str(info.value) and "SystemStructure.ssd" in str(info.value)


def test_an_fmu_path_that_is_a_folder_is_called_a_folder(fmus, tmp_path):
    folder_fmu = tmp_path / "PcmOscillatorA.fmu"
    folder_fmu.mkdir()
    path = oscillator_ssd(tmp_path, {**fmus, "PcmOscillatorA": folder_fmu})
    with pytest.raises(MissingFileError) as info:
        master.read_scenario(path)
    assert "is a folder" in str(info.value) and "not found" not in str(info.value)


def test_a_signal_during_an_fmi_call_waits_for_the_call_to_return(fmus, tmp_path):
    """A SIGINT handled while an FMU's Python code runs would raise KeyboardInterrupt inside the
    FMU (pythonfmu: fmi2Fatal); the master delivers it when the call returns, as a
    KeyboardInterrupt in its own code, and frees every instance."""
    path = with_faulty(tmp_path, fmus, {"interrupt_at": 0.3})
    with pytest.raises(KeyboardInterrupt) as info:
        master.simulate(path)
    summary = info.value.summary
    assert not summary.complete and summary.error.startswith("KeyboardInterrupt")
    assert summary.end_time == pytest.approx(0.3)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    assert master.simulate(with_faulty(tmp_path / "after", fmus, {}), stop_time=0.1).complete


def test_sys_path_does_not_grow_with_every_instantiation(fmus, tmp_path):
    """pythonfmu adds the FMU's resources/ to sys.path at every instantiation."""
    import sys
    path = oscillator_ssd(tmp_path, fmus, settings={"stepSize": "0.01"}, stop=0.05)
    master.simulate(path)
    entries = len(sys.path)
    for _ in range(5):
        master.simulate(path)
    assert len(sys.path) == entries


@pytest.mark.parametrize("compression", [zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED])
def test_an_entry_whose_data_fail_their_crc_is_named(tmp_path, compression):
    good = tmp_path / "model.fmu"
    with zipfile.ZipFile(good, "w", compression) as zf:
        zf.writestr("modelDescription.xml", "<fmiModelDescription/>" * 50)
        zf.writestr("resources/slave.py", "x = 1\n" * 200)
    broken = corrupt_one_entry(good, tmp_path / "broken.fmu", "slave.py")
    master.archive.check_archive(good)
    with pytest.raises(InvalidScenarioError) as info:
        master.archive.check_archive(broken)
    message = str(info.value)
    assert message.startswith(str(broken)) and "entry 'resources/slave.py'" in message
    if compression == zipfile.ZIP_STORED:
        assert "CRC" in message
