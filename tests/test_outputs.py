"""The output-folder policy (pantocat.outputs), as every command that writes a folder uses it."""
from __future__ import annotations

import json
import os

import pytest

from pantocat.cli import main
from pantocat.outputs import OutputFolder, OutputFolderError

SMALL = ["--set", "catenary.geometry.n_spans=4"]


def summary_of(folder):
    return json.loads((folder / "summary.json").read_text())


def no_temporary_files(folder):
    return [p.name for p in folder.rglob(".*") if p.name.endswith((".part", ".part.png", ".part.csv"))
            or p.name.startswith((".summary.json.", ".pantocat-probe."))]


def test_summary_is_written_first_as_running_and_files_are_listed_as_written(tmp_path):
    folder = OutputFolder(tmp_path / "new" / "run", "run")
    assert summary_of(folder.path) == {"command": "run", "status": "running", "complete": False,
                                       "reason": None, "files": ["summary.json"]}
    folder.write("a.txt", lambda path: path.write_text("a"))
    folder.file("not_yet.csv")  # claimed, not written: not listed
    folder.finish("complete", answer=42)
    summary = summary_of(folder.path)
    assert summary["status"] == "complete" and summary["complete"] and summary["answer"] == 42
    assert summary["files"] == ["summary.json", "a.txt"]


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary_one(tmp_path):
    folder = OutputFolder(tmp_path, "run")
    folder.write("plot.png", lambda path: path.write_bytes(b"old"))

    def interrupted(path):
        path.write_bytes(b"half")
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        folder.write("plot.png", interrupted)
    assert (tmp_path / "plot.png").read_bytes() == b"old"
    assert no_temporary_files(tmp_path) == []


def earlier_run(folder, *, extra=()):
    """A finished run in ``folder``: summary, results, a plot and a run folder of its own."""
    run = OutputFolder(folder, "validate en50318")
    run.write("results.csv", lambda path: path.write_text("time\n0\n"))
    run.write("contact_force.png", lambda path: path.write_bytes(b"png"))
    inner = OutputFolder(run.file("en50318_250kmh_fmu"), "run")
    inner.write("results.csv", lambda path: path.write_text("time\n"))
    inner.finish("complete")
    run.finish("complete")
    for name in extra:
        (folder / name).write_text("mine")


def test_a_folder_holding_an_earlier_run_is_refused_unless_overwrite(tmp_path):
    earlier_run(tmp_path)
    with pytest.raises(OutputFolderError, match="holds an earlier run.*--overwrite") as info:
        OutputFolder(tmp_path, "run")
    assert str(tmp_path) in str(info.value)
    assert summary_of(tmp_path)["complete"] is True  # untouched


def test_overwrite_removes_every_file_of_the_earlier_run_and_nothing_else(tmp_path):
    earlier_run(tmp_path, extra=["notes.txt"])
    folder = OutputFolder(tmp_path, "run", overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "summary.json"]
    assert summary_of(tmp_path)["status"] == "running"
    folder.finish("failed", "a reason")
    assert summary_of(tmp_path)["reason"] == "a reason" and summary_of(tmp_path)["complete"] is False


def test_a_folder_with_files_that_are_no_run_is_refused_unless_overwrite(tmp_path):
    (tmp_path / "thesis.tex").write_text("")
    with pytest.raises(OutputFolderError, match="not empty.*thesis.tex"):
        OutputFolder(tmp_path, "run")
    OutputFolder(tmp_path, "run", overwrite=True)
    assert (tmp_path / "thesis.tex").exists()


def test_a_refused_attempt_is_replaced_without_asking(tmp_path):
    OutputFolder(tmp_path, "run").finish("failed", "unknown parameter")
    OutputFolder(tmp_path, "run")  # nothing but its summary: nothing to protect


def unusable_folders(tmp_path):
    (tmp_path / "file").write_text("")
    return {"a file": tmp_path / "file", "under a file": tmp_path / "file" / "out",
            "in /proc": "/proc/pantocat-out", "not writable": "/proc/self"}


@pytest.mark.parametrize("case", ["a file", "under a file", "in /proc", "not writable"])
@pytest.mark.parametrize("command", [["run", "scenarios/en50318_250kmh.ssd", "--stop-time", "0.01"],
                                     ["validate", "en50318", *SMALL]])
def test_an_unusable_out_is_refused_with_exit_2_naming_it(tmp_path, capsys, command, case):
    target = unusable_folders(tmp_path)[case]
    assert main(command + ["--out", str(target), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert err.startswith(f"pantocat: error: --out {target}")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through permission bits")
def test_a_read_only_folder_is_refused(tmp_path):
    tmp_path.chmod(0o500)
    try:
        with pytest.raises(OutputFolderError, match="cannot write"):
            OutputFolder(tmp_path, "run")
    finally:
        tmp_path.chmod(0o700)


def test_validate_into_an_earlier_validation_needs_overwrite_and_then_leaves_no_old_file(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["validate", "en50318", "--speed", "250", "--no-progress", "--out", str(out)] + SMALL) in (0, 1)
    first = summary_of(out)
    assert first["complete"] and "en50318_250kmh.csv" in first["files"] and first["report"]["runs"]
    capsys.readouterr()
    assert main(["validate", "en50318", "--speed", "300", "--no-progress", "--out", str(out)] + SMALL) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["validate", "en50318", "--speed", "300", "--no-progress", "--out", str(out), "--overwrite",
                 "--json", str(out / "report.json")] + SMALL) in (0, 1)
    names = sorted(p.name for p in out.iterdir())
    assert not any("250" in name for name in names), names
    assert sorted(summary_of(out)["files"]) == names


def test_files_written_atomically_get_the_umask_s_permissions_not_the_temporary_file_s(tmp_path):
    """mkstemp makes its file 0600: renamed into place as it is, a shared sweep folder's results could
    be read by their owner alone. They get what any file gets (0666 less the umask), as results.csv does."""
    folder = OutputFolder(tmp_path / "run", "run")
    folder.write("table.csv", lambda path: path.write_text("a\n1\n"))
    folder.save()
    plain = tmp_path / "run" / "plain.txt"
    plain.write_text("x")
    expected = plain.stat().st_mode & 0o777
    assert expected & 0o044          # the test's umask lets others read (else it shows nothing)
    for name in ("table.csv", "summary.json"):
        assert (tmp_path / "run" / name).stat().st_mode & 0o777 == expected
