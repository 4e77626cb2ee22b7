"""SIGINT and SIGTERM sent to a `pantocat` process at start-up, initialization, stepping and writing:
exit 130/143, one line, summary.json marked interrupted with the reason, the rows so far kept,
no temporary file left. Each signal is sent when a marker shows the process is where it should be
(a loaded library, a file, a row), never after a fixed sleep."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT

PANTOCAT = Path(sys.executable).with_name("pantocat")  # the installed script (pantocat.launch)
MARKER_TIMEOUT_S = 180.0  # a shared, slow machine: generous, as nothing waits this long when all is well


@pytest.fixture
def private_tmp(tmp_path):
    """The child's TMPDIR: whatever it leaves there, it left."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    return folder


def start(args, private_tmp, *, python_code=None):
    env = {**os.environ, "TMPDIR": str(private_tmp)}
    command = [sys.executable, "-c", python_code, *args] if python_code else [str(PANTOCAT), *args]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            cwd=ROOT)


def wait_for(process, condition, what):
    deadline = time.monotonic() + MARKER_TIMEOUT_S
    while not condition():
        if process.poll() is not None:
            pytest.fail(f"the process ended (status {process.returncode}) before {what}: {process.stderr.read()}")
        if time.monotonic() > deadline:
            process.kill()
            pytest.fail(f"no sign of {what} within {MARKER_TIMEOUT_S:g} s")
        time.sleep(0.01)


def finish(process):
    out, err = process.communicate(timeout=MARKER_TIMEOUT_S)
    lines = err.strip().splitlines()
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    return process.returncode, lines[0]


def loaded(process, library: str):
    def check():
        try:
            return library in Path(f"/proc/{process.pid}/maps").read_text()
        except OSError:
            return False
    return check


def data_rows(csv_path: Path) -> int:
    try:
        return max(len(csv_path.read_text().splitlines()) - 1, 0)
    except OSError:
        return 0


def summary_of(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def run_args(project_tree, out, *extra):
    return ["run", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--out", str(out), "--no-progress", *extra]


def test_sigint_while_starting_up(project_tree, tmp_path, private_tmp):
    """While Python imports numpy, scipy, numba and the models (a second or more)."""
    process = start(run_args(project_tree, tmp_path / "out"), private_tmp)
    wait_for(process, loaded(process, "numpy"), "numpy being imported")
    process.send_signal(signal.SIGINT)
    status, line = finish(process)
    assert status == 130 and line.startswith("pantocat: interrupted by SIGINT")
    assert list(private_tmp.iterdir()) == []


def test_sigterm_while_initializing(project_tree, tmp_path, private_tmp):
    out = tmp_path / "out"
    process = start(run_args(project_tree, out), private_tmp)
    # the FMUs are being extracted and instantiated (the catenary's initialization takes a second)
    wait_for(process, lambda: any(p.name.startswith("pantocat_fmus_") for p in private_tmp.iterdir()),
             "the FMUs being extracted")
    process.send_signal(signal.SIGTERM)
    status, line = finish(process)
    assert status == 143 and line.startswith("pantocat: interrupted by SIGTERM while")
    summary = summary_of(out)
    assert summary["status"] == "interrupted" and summary["complete"] is False
    assert summary["reason"].startswith("interrupted by SIGTERM while")
    assert summary["reason"] in line
    assert list(private_tmp.iterdir()) == []


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_while_stepping_keeps_every_row(project_tree, tmp_path, private_tmp, signum, status):
    out = tmp_path / "out"
    process = start(run_args(project_tree, out), private_tmp)
    wait_for(process, lambda: data_rows(out / "results.csv") >= 2, "rows in results.csv")
    seen = data_rows(out / "results.csv")
    process.send_signal(signum)
    code, line = finish(process)
    assert code == status
    assert f"interrupted by {signal.Signals(signum).name} while stepping" in line and str(out) in line
    summary = summary_of(out)
    assert summary["status"] == "interrupted" and "while stepping (t = " in summary["reason"]
    rows = (out / "results.csv").read_text().splitlines()[1:]
    assert len(rows) >= seen and len(rows) == summary["rows"]
    assert float(rows[-1].split(",")[0]) == pytest.approx(summary["end_time"])
    assert sorted(summary["files"]) == ["results.csv", "summary.json"]
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "summary.json"]
    assert list(private_tmp.iterdir()) == []


SIGNAL_WHILE_WRITING = """
import os, signal, sys
import pantocat.cosim as cosim
evaluate = cosim.evaluate
def evaluate_then_signal(*args, **kwargs):
    # the signal arrives in the middle of the writing stage, after the run's last step
    os.kill(os.getpid(), signal.SIGTERM)
    return evaluate(*args, **kwargs)
cosim.evaluate = evaluate_then_signal
from pantocat.launch import main
sys.exit(main(sys.argv[1:]))
"""


def test_sigterm_while_writing(project_tree, tmp_path, private_tmp):
    out = tmp_path / "out"
    process = start(run_args(project_tree, out, "--stop-time", "0.02"), private_tmp, python_code=SIGNAL_WHILE_WRITING)
    status, line = finish(process)
    assert status == 143 and "while evaluating and writing the results" in line
    summary = summary_of(out)
    assert summary["status"] == "interrupted" and summary["steps"] == 20 and summary["rows"] == 21
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "summary.json"]  # no half-written file
    assert list(private_tmp.iterdir()) == []


def test_sigint_during_validate_via_fmu_writes_the_json_of_what_completed(project_tree, tmp_path, private_tmp):
    out, report = tmp_path / "out", tmp_path / "report.json"
    process = start(["validate", "en50318", "--via", "fmu", "--speed", "250", "--no-progress", "--out", str(out),
                     "--json", str(report), "--scenario", str(project_tree / "scenarios" / "en50318_250kmh.ssd")],
                    private_tmp)
    inner = out / "en50318_250kmh_fmu"
    wait_for(process, lambda: data_rows(inner / "results.csv") >= 2, "rows of the FMU run")
    process.send_signal(signal.SIGINT)
    status, line = finish(process)
    assert status == 130 and "interrupted by SIGINT" in line and "0 of 1 run(s)" in line
    partial = json.loads(report.read_text())
    assert partial["complete"] is False and partial["runs"] == [] and "SIGINT" in partial["reason"]
    assert summary_of(out)["status"] == "interrupted"
    assert summary_of(inner)["status"] == "interrupted" and data_rows(inner / "results.csv") >= 2
    assert list(private_tmp.iterdir()) == []


def test_an_interrupt_that_c_code_turned_into_another_exception_is_still_an_interrupt(monkeypatch, capsys):
    """numpy's import, interrupted, raises ImportError (seen in this suite); any exception raised
    while an interrupt is under way ends the command as that interrupt."""
    import pantocat.cli

    def interrupted_inside_c_code(args):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)  # the handler runs here
        except KeyboardInterrupt as interrupt:
            raise ImportError("PyCapsule_Import could not import module 'datetime'") from interrupt
        pytest.fail("no signal arrived")

    parser = pantocat.cli.build_parser
    monkeypatch.setattr(pantocat.cli, "build_parser", lambda: _with_handler(parser(), interrupted_inside_c_code))
    assert pantocat.cli.main(["catenary", "presag"]) == 143
    err = capsys.readouterr().err.strip()
    assert err == "pantocat: interrupted by SIGTERM"
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # restored after the command


def _with_handler(parser, handler):
    """The parser, with every command handled by ``handler``."""
    parse = parser.parse_args

    def parse_args(argv=None):
        args = parse(argv)
        args.handler = handler
        return args
    parser.parse_args = parse_args
    return parser
