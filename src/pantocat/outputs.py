"""Output folders: one policy for every command that writes one (run, validate, the studies).

- An unusable folder is refused before any computation, with
  :class:`OutputFolderError` naming it: a path that is a file or lies under one,
  that cannot be created, or where a file cannot be written (tried, not guessed
  from permission bits: ``/proc``, read-only mounts).
- A folder that holds an earlier run (its ``summary.json``), or other files, is
  refused unless ``overwrite``; then every file the earlier run listed in its
  summary is removed first (a sub-folder it listed as a run of its own, likewise),
  so that no file of an older run ever sits beside a newer one. Files it did not
  write are left alone. An earlier run that wrote nothing but its summary (its
  input was refused) holds nothing to protect: it is replaced without asking.
- A command that resumes its own earlier work (``pantocat sweep``) passes
  ``resume=True`` once it has judged the earlier summary to be of the same work:
  an earlier summary of the same command is then taken over, its files kept and
  still listed, nothing removed.
- ``summary.json`` is written at the start (``"status": "running"``,
  ``"complete": false``) and rewritten as the command goes and at its end:
  ``"complete"``, ``"failed"`` or ``"interrupted"``, with the ``reason``. It lists
  the ``files`` written so far.
- Every file goes in atomically (:meth:`OutputFolder.write`): written beside its
  place under a temporary name and renamed; an interrupted write leaves the old
  state and no temporary file.
"""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterator

_UMASK = os.umask(0)
os.umask(_UMASK)   # the process's umask, read once (umask() can only be read by setting it)

SUMMARY = "summary.json"
STATUSES = ("running", "complete", "failed", "interrupted")


class OutputFolderError(ValueError):
    """The output folder cannot be used; the message names it (a ValueError: unusable input)."""


def earlier_summary(folder: str | Path) -> dict | None:
    """The summary an earlier command left in ``folder`` (None: no readable one)."""
    try:
        summary = json.loads((Path(folder) / SUMMARY).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None


def _earlier_files(folder: Path) -> list[str] | None:
    """The files an earlier run listed in ``folder/summary.json`` (None: no readable summary)."""
    summary = earlier_summary(folder)
    if summary is None:
        return None
    files = summary.get("files")
    return [f for f in files if isinstance(f, str)] if isinstance(files, list) else []


def _remove_run(folder: Path) -> None:
    """Remove the files of the run in ``folder`` (as its summary lists them), then the summary."""
    root = folder.resolve()
    for name in _earlier_files(folder) or []:
        target = (folder / name)
        if root not in target.resolve().parents:
            continue  # a listed name outside the folder is not ours to remove
        if target.is_dir():
            if (target / SUMMARY).is_file():
                _remove_run(target)
            with contextlib.suppress(OSError):
                target.rmdir()  # only if nothing else is left in it
        else:
            with contextlib.suppress(FileNotFoundError):
                target.unlink()
    with contextlib.suppress(FileNotFoundError):
        (folder / SUMMARY).unlink()


class OutputFolder:
    """The folder a command writes; see the module docstring for the policy.

    ``command`` names the command in the summary (``"run"``, ``"validate en50318"``).
    ``resume``: take over an earlier summary of ``command`` in the folder, keeping its files
    (``resumed`` tells whether there was one).
    """

    def __init__(self, path: str | Path, command: str, *, overwrite: bool = False, option: str = "--out",
                 resume: bool = False):
        self.path = Path(path)
        self.option = option
        self.files: list[str] = [SUMMARY]
        self.summary: dict = {"command": command, "status": "running", "complete": False,
                              "reason": None, "files": self.files}
        self.resumed = False
        self._claim(overwrite, resume)
        self.save()

    def _refuse(self, why: str) -> OutputFolderError:
        return OutputFolderError(f"{self.option} {self.path}: {why}")

    def _claim(self, overwrite: bool, resume: bool) -> None:
        path = self.path
        if path.exists() and not path.is_dir():
            raise self._refuse("is a file, not a folder")
        blocking = next((parent for parent in path.parents if parent.exists()), None)
        if blocking is not None and not blocking.is_dir():
            raise self._refuse(f"lies under {blocking}, which is a file, not a folder")
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise self._refuse(f"cannot create the folder ({err.strerror})") from None
        try:  # tried, not judged from permission bits (root, /proc, read-only mounts)
            handle, probe = tempfile.mkstemp(dir=path, prefix=".pantocat-probe.")
            os.close(handle)
            os.unlink(probe)
        except OSError as err:
            raise self._refuse(f"cannot write in the folder ({err.strerror})") from None
        try:
            held = sorted(entry.name for entry in path.iterdir())
        except OSError as err:
            raise self._refuse(f"cannot list the folder ({err.strerror})") from None
        if not held:
            return
        earlier = _earlier_files(path)
        if resume and not overwrite and earlier is not None \
                and earlier_summary(path).get("command") == self.summary["command"]:
            self.files[:] = [SUMMARY] + [name for name in earlier if name != SUMMARY]
            self.resumed = True
            return
        if earlier is not None and held == [SUMMARY] and set(earlier) <= {SUMMARY}:
            overwrite = True  # a refused attempt: nothing but its summary
        if not overwrite:
            what = ("holds an earlier run (summary.json)" if earlier is not None
                    else f"is not empty ({', '.join(held[:3])}{', ...' if len(held) > 3 else ''})")
            raise self._refuse(f"{what}; choose another folder or pass --overwrite")
        if earlier is not None:
            try:
                _remove_run(path)
            except OSError as err:
                raise self._refuse(f"cannot remove the earlier run's files ({err.strerror})") from None

    def file(self, name: str) -> Path:
        """The path of ``name`` in the folder, listed in the summary as written by this run."""
        if name not in self.files:
            self.files.append(name)
        return self.path / name

    @contextlib.contextmanager
    def writing(self, name: str) -> Iterator[Path]:
        """A temporary path to write ``name`` to; renamed into place when the block succeeds."""
        target = self.file(name)
        handle, temporary = tempfile.mkstemp(dir=self.path, prefix=f".{target.name}.",
                                          suffix=f".part{target.suffix}")  # (writers that go by the suffix)
        os.close(handle)
        try:
            yield Path(temporary)
            # mkstemp makes the file private (0600); a result is made as any other file is (umask)
            os.chmod(temporary, 0o666 & ~_UMASK)
            os.replace(temporary, target)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temporary)
            raise

    def write(self, name: str, write: Callable[[Path], None]) -> Path:
        """``write(path)`` a file for ``name``, atomically (see :meth:`writing`)."""
        with self.writing(name) as temporary:
            write(temporary)
        return self.path / name

    def save(self) -> None:
        """Write the summary as it is now (``files``: those of this run that exist by now)."""
        self.summary["files"] = [name for name in self.files
                                 if name == SUMMARY or (self.path / name).exists()]
        text = json.dumps(self.summary, indent=2) + "\n"
        try:
            with self.writing(SUMMARY) as temporary:
                temporary.write_text(text, encoding="utf-8")
        except OSError as err:
            raise self._refuse(f"cannot write {SUMMARY} ({err.strerror})") from None

    def update(self, **fields) -> None:
        """Add ``fields`` to the summary and save it."""
        self.summary.update(fields)
        self.save()

    def finish(self, status: str, reason: str | None = None, **fields) -> None:
        """The command's end: ``status`` (see STATUSES) and why, saved with ``fields``."""
        assert status in STATUSES[1:], status
        self.summary.update(fields)
        self.summary.update(status=status, complete=status == "complete", reason=reason)
        self.save()
