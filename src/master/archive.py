"""ZIP archives (``.ssp``, ``.fmu``): listed and extracted safely.

An entry whose name is absolute, has a drive, or climbs out with ``..`` would be
written outside the extraction folder ("zip-slip"); such archives are refused
with :class:`~master.errors.UnsafeArchiveError` naming the archive and the entry,
before anything is written. An archive that cannot be read whole (not a ZIP,
truncated, an entry whose data fail their CRC or cannot be decompressed) is refused
with :class:`~master.errors.InvalidScenarioError` naming the archive (and the entry).
"""
from __future__ import annotations

import os
import zipfile
import zlib
from pathlib import Path, PurePosixPath, PureWindowsPath

from .errors import InvalidScenarioError, MissingFileError, UnsafeArchiveError

# what zipfile raises for an archive that is damaged somewhere past its central directory
_UNREADABLE = (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, ValueError)


def _unsafe(name: str) -> bool:
    if not name:
        return True
    for pure in (PurePosixPath(name), PureWindowsPath(name)):
        if pure.is_absolute() or pure.drive or pure.root:
            return True
        if ".." in pure.parts:
            return True
    return False


def check_archive(archive: str | Path) -> list[str]:
    """Return the entry names of ``archive``; raise if one is unsafe or it is no ZIP."""
    archive = Path(archive)
    if archive.is_dir():
        raise MissingFileError("is a folder, not an archive file", file=archive)
    if not archive.is_file():
        raise MissingFileError("file not found", file=archive)
    try:
        with zipfile.ZipFile(archive) as zf:
            names = zf.namelist()
            corrupt = zf.testzip()  # reads every entry: CRC and decompression
    except _UNREADABLE as err:
        raise InvalidScenarioError(f"not a readable ZIP archive ({err})", file=archive) from None
    except OSError as err:
        raise MissingFileError(f"cannot be read ({err.strerror})", file=archive) from None
    if corrupt is not None:
        raise InvalidScenarioError(f"corrupt archive: entry '{corrupt}' fails its CRC check",
                                   file=archive, name=corrupt)
    for name in names:
        if _unsafe(name):
            raise UnsafeArchiveError(
                f"unsafe entry '{name}': it would be extracted outside the target folder; "
                "refusing to extract the archive", file=archive, name=name)
    return names


def extract(archive: str | Path, dest: str | Path) -> Path:
    """Extract ``archive`` into the folder ``dest`` (created), refusing unsafe entries."""
    archive, dest = Path(archive), Path(dest)
    check_archive(archive)
    dest.mkdir(parents=True, exist_ok=True)
    root = dest.resolve()
    with zipfile.ZipFile(archive) as zf:
        for info in zf.infolist():
            target = (root / info.filename).resolve()
            if target != root and root not in target.parents:  # belt and braces (symlinked dest)
                raise UnsafeArchiveError(
                    f"unsafe entry '{info.filename}': it would be extracted outside the "
                    "target folder", file=archive, name=info.filename)
            try:
                zf.extract(info, root)
            except _UNREADABLE as err:  # changed since check_archive read it
                raise InvalidScenarioError(f"entry '{info.filename}' cannot be extracted ({err})",
                                           file=archive, name=info.filename) from None
            mode = (info.external_attr >> 16) & 0o777
            if mode and not info.is_dir():
                os.chmod(target, mode | 0o600)
    return dest
