"""ZIP archives (``.ssp``, ``.fmu``): listed and extracted safely; an ``.ssd`` packed as an ``.ssp``.

An entry whose name is absolute, has a drive, or climbs out with ``..`` would be
written outside the extraction folder ("zip-slip"); such archives are refused
with :class:`~master.errors.UnsafeArchiveError` naming the archive and the entry,
before anything is written. An archive that cannot be read whole (not a ZIP,
truncated, an entry whose data fail their CRC or cannot be decompressed) is refused
with :class:`~master.errors.InvalidScenarioError` naming the archive (and the entry).
"""
from __future__ import annotations

import os
import re
import zipfile
import zlib
from pathlib import Path, PurePosixPath, PureWindowsPath
from xml.etree import ElementTree as ET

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


# Archives read whole already, by (path, size, modification time): a scenario run again in one
# process (a study, a soak) does not decompress its FMUs again; a file that changed is read again.
_CHECKED: dict[tuple[str, int, int], list[str]] = {}


def check_archive(archive: str | Path) -> list[str]:
    """Return the entry names of ``archive``; raise if one is unsafe, cannot be read whole
    (every entry is decompressed and its CRC checked), or it is no ZIP."""
    archive = Path(archive)
    if archive.is_dir():
        raise MissingFileError("is a folder, not an archive file", file=archive)
    if not archive.is_file():
        raise MissingFileError("file not found", file=archive)
    stat = archive.stat()
    key = (str(archive.resolve()), stat.st_size, stat.st_mtime_ns)
    if key in _CHECKED:
        return list(_CHECKED[key])
    names = _read_whole(archive)
    _CHECKED[key] = names
    return list(names)


def _read_whole(archive: Path) -> list[str]:
    try:
        with zipfile.ZipFile(archive) as zf:
            names = zf.namelist()
            for info in zf.infolist():
                try:
                    with zf.open(info) as entry:
                        while entry.read(1 << 20):
                            pass
                except _UNREADABLE as err:
                    raise InvalidScenarioError(f"corrupt archive: entry '{info.filename}' cannot be read ({err})",
                                               file=archive, name=info.filename) from None
    except _UNREADABLE as err:
        raise InvalidScenarioError(f"not a readable ZIP archive ({err})", file=archive) from None
    except OSError as err:
        raise MissingFileError(f"cannot be read ({err.strerror})", file=archive) from None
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


_SOURCES = ("{http://ssp-standard.org/SSP1/SystemStructureDescription}Component",
            "{http://ssp-standard.org/SSP1/SystemStructureDescription}ParameterBinding")


def pack(ssd: str | Path, target: str | Path, files: dict[str, Path] | None = None) -> Path:
    """Pack the scenario ``ssd`` and the files it refers to into the ``.ssp`` archive ``target``.

    The archive holds ``SystemStructure.ssd`` at its root and every FMU and parameter file
    that a component or binding names by ``source``, under ``resources/`` (the SSD's
    ``source`` attributes rewritten to match; the rest of the file, comments included, is
    kept as it is), which is the layout every SSP importer reads. ``files`` maps a file name
    to the file to pack in its place (e.g. a freshly built FMU); other sources are resolved
    against the SSD's folder.
    """
    ssd, target, files = Path(ssd), Path(target), files or {}
    text = ssd.read_text(encoding="utf-8")
    try:
        root = ET.fromstring(text.encode("utf-8"))
    except ET.ParseError as err:
        raise InvalidScenarioError(f"not well-formed XML ({err})", file=ssd) from None
    entries: dict[str, Path] = {}
    for element in root.iter():
        source = element.get("source") if element.tag in _SOURCES else None
        if source is None:
            continue
        name = PurePosixPath(source).name
        path = files.get(name) or ssd.parent / source
        if not path.is_file():
            raise MissingFileError(f"'{source}' not found (looked for {path})", file=ssd, name=source)
        entries[source] = path
    for source in entries:
        text = re.sub(f'source="{re.escape(source)}"', f'source="resources/{PurePosixPath(source).name}"', text)
    partial = target.with_name(target.name + ".partial")
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(partial, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", text)
        for source, path in entries.items():
            zf.write(path, f"resources/{PurePosixPath(source).name}")
    os.replace(partial, target)
    return target
