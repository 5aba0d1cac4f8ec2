"""FMU files: where an FMU named in a model file is, its zip checked and unpacked into a
private folder (members escaping it refused), the platforms it has binaries for, folders of
killed runs removed, its hash."""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from cosim.errors import ModelError


def resolve_fmu(spec: str | Path, base: Path | None = None) -> Path:
    """An FMU file: a path (absolute, relative to ``base`` or to the working folder), or
    the name of one of our FMUs built from ``fmus/`` (e.g. "HydraulicCylinder")."""
    p = Path(spec)
    candidates = [p] if p.is_absolute() else [p, *([base / p] if base else [])]
    for c in candidates:
        if c.is_file():
            return c.resolve()
        if c.is_dir():  # an unpacked FMU, or a folder of FMUs
            raise ModelError(f"FMU {str(spec)!r} is a folder; name the .fmu file (zip "
                             "it first if it is an unpacked FMU)")
    if p.suffix != ".fmu" and p.name == str(spec):
        try:
            from cosim.hydraulics.build import fmu_path
        except ImportError:
            fmu_path = None
        if fmu_path is not None:
            return Path(fmu_path(str(spec)))
    where = ", ".join(str(c.parent.resolve()) for c in candidates)
    raise ModelError(f"FMU file {str(spec)!r} not found (looked in {where}); build it with "
                     "'cosim fmus build' or fix the path")  # fmt: skip


def _corrupt(fmu: Path, exc: Exception) -> ModelError:
    what = "SSP" if fmu.suffix.lower() == ".ssp" else "FMU"  # both zips, checked alike
    return ModelError(f"{what} {fmu} is not a valid zip archive ({exc}); the file is corrupt "
                      f"or not an {what}, rebuild or download it again")


def _check_members(fmu: Path, zf: zipfile.ZipFile, root: Path) -> None:
    for info in zf.infolist():
        name = PurePosixPath(info.filename.replace("\\", "/"))
        target = (root / name).resolve()
        if name.is_absolute() or ".." in name.parts or not target.is_relative_to(root):
            raise ModelError(f"FMU {fmu} holds the path {info.filename!r} that escapes its "
                             "folder; refusing to unpack it (rebuild the FMU)")
        if (info.external_attr >> 16) & 0o170000 == 0o120000:
            raise ModelError(f"FMU {fmu} holds a symbolic link {info.filename!r}; refusing "
                             "to unpack it (rebuild the FMU)")


def check_fmu_zip(fmu: Path) -> None:
    """Raise :class:`ModelError` if the FMU is not a sound zip or holds paths that would
    escape the folder it is unpacked into (absolute, '..', symbolic links)."""
    try:
        with zipfile.ZipFile(fmu) as zf:
            _check_members(fmu, zf, Path(tempfile.gettempdir()).resolve() / "fmu")
            bad = zf.testzip()
    except (zipfile.BadZipFile, OSError) as exc:
        raise _corrupt(fmu, exc) from None
    if bad is not None:
        raise _corrupt(fmu, ValueError(f"bad CRC of {bad}"))


def safe_extract(fmu: Path, dest: Path) -> Path:
    """Unpack the FMU zip into ``dest`` after the checks of :func:`check_fmu_zip`."""
    root = dest.resolve()
    try:
        with zipfile.ZipFile(fmu) as zf:
            _check_members(fmu, zf, root)
            zf.extractall(root)
    except zipfile.BadZipFile as exc:
        raise _corrupt(fmu, exc) from None
    return root


_STALE_CHECKED = False


def remove_stale_folders() -> list[Path]:
    """Remove the FMU folders ``cosim_<pid>_*`` in the temp folder left by processes that
    no longer run (a killed run); once per process. Returns what was removed."""
    global _STALE_CHECKED
    if _STALE_CHECKED:
        return []
    _STALE_CHECKED = True
    removed = []
    for d in Path(tempfile.gettempdir()).glob("cosim_*_*"):
        pid = d.name.split("_")[1]
        if not (pid.isdigit() and d.is_dir()) or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
        except PermissionError:
            pass
    return removed


def file_sha256(path: Path) -> str:
    """SHA-256 hex digest of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def binary_platforms(fmu: Path) -> list[str]:
    """The platforms an FMU has binaries for (``binaries/<platform>/``, e.g. linux64 for
    FMI 1 and 2, x86_64-linux for FMI 3)."""
    with zipfile.ZipFile(fmu) as zf:
        parts = [PurePosixPath(n.replace("\\", "/")).parts for n in zf.namelist()]
    return sorted({p[1] for p in parts if len(p) > 2 and p[0] == "binaries"})


def missing_binary(fmu: Path, major: int, model_identifier: str) -> str | None:
    """The binary of ``model_identifier`` for this platform that the FMU lacks
    (``binaries/<platform>/<identifier>.so``), or None if it has it."""
    import fmpy

    here = fmpy.platform_tuple if major == 3 else fmpy.platform
    lib = f"binaries/{here}/{model_identifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(fmu) as zf:
        return None if lib in zf.namelist() else lib


def check_platform(fmu: Path, major: int, model_identifier: str) -> None:
    """Raise :class:`ModelError` if the FMU has no binary of ``model_identifier`` for this
    platform, naming the platforms it has."""
    lib = missing_binary(fmu, major, model_identifier)
    if lib is None:
        return
    has, here = binary_platforms(fmu), lib.split("/")[1]
    raise ModelError(f"FMU {fmu.name} has no binary for this platform ({lib} is missing; it "
                     f"has {', '.join(has) if has else 'no binaries at all'}); ask for an "
                     f"export for {here}, or build it from its sources")
