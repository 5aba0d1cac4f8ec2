"""Where cosim finds its model files and FMUs, from a checkout or an installed package."""

from __future__ import annotations

import os
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def cache_dir() -> Path:
    """The user cache of cosim (``$XDG_CACHE_HOME/cosim``, default ``~/.cache/cosim``):
    FMUs built for an installed package, tuned PID gains."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cosim"


def repo_root() -> Path | None:
    """The checkout's root folder (holding ``pyproject.toml`` and ``models/``), if any."""
    root = _PKG.parent.parent
    return root if (root / "models").is_dir() and (root / "pyproject.toml").is_file() else None


def models_dir() -> Path:
    """The folder of machine, hydraulics, stand and scenario TOML files."""
    env = os.environ.get("COSIM_MODELS_DIR")
    if env:
        return Path(env)
    root = repo_root()
    return root / "models" if root else _PKG / "data" / "models"


def load_toml(name: str | Path, what: str = "model file", check: bool = True,
              ) -> tuple[dict, Path]:
    """Read a TOML ``what`` (a path, or a name in :func:`models_dir`): its tables and path.
    Where ``what`` names a file kind of :mod:`cosim.schema` ("scenario", "machine file",
    "hydraulics file", "system file", "sweep file"), the tables are checked against its
    schema (unless ``check`` is false): :class:`~cosim.errors.ModelError` with the first
    error. A file read before with the same content is not parsed or checked again (a
    copy of its tables: a study runs case after case on the same files)."""
    import copy
    import tomllib

    from cosim.errors import ModelError

    p = model_file(str(name))
    text = p.read_text()
    key = (str(p), what, check, text)
    data = _TOML_CACHE.get(key)
    if data is not None:
        return copy.deepcopy(data), p
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"{what} {p} is not valid TOML: {exc}") from None
    if check:
        from cosim.schema.kinds import kind_of_what, other_kind

        kind = kind_of_what(what)
        if kind is not None:
            other = other_kind(data, str(p), kind)
            if other:
                raise ModelError(other)
            kind.validate(data, str(p))
    if len(_TOML_CACHE) >= _TOML_CACHE_SIZE:
        del _TOML_CACHE[next(iter(_TOML_CACHE))]
    _TOML_CACHE[key] = copy.deepcopy(data)
    return data, p


#: the tables of the files :func:`load_toml` read and checked, by path, kind and content
_TOML_CACHE: dict[tuple[str, str, bool, str], dict] = {}
_TOML_CACHE_SIZE = 32


def resolve_included(name: str | Path, base: Path | None, what: str = "model file") -> Path:
    """A file that another file names: an absolute path, else relative to the folder
    ``base`` of the naming file, else a name in :func:`models_dir`; resolved (absolute).

    :class:`~cosim.errors.ModelError` naming ``what`` and the folders looked in if none
    exists."""
    p = Path(name)
    candidates = [p] if p.is_absolute() else [*([base / p] if base else []), models_dir() / p]
    if not p.suffix:
        candidates += [c.with_suffix(".toml") for c in candidates]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    from cosim.errors import ModelError

    where = " and ".join(dict.fromkeys(str(c.parent) for c in candidates))
    raise ModelError(f"{what} {str(name)!r} not found (looked in {where}); fix the name or "
                     "put the file next to the file that names it")


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def model_file(name: str) -> Path:
    """Resolve a model file: an existing path, or a name inside :func:`models_dir`."""
    from cosim.errors import ModelError

    p = Path(name)
    if p.is_file():
        return p
    if p.is_dir():
        files = sorted(f.name for f in p.glob("*.toml"))[:3]
        raise ModelError(f"{name!r} is a folder; name a file in it"
                         + (f", e.g. {p / files[0]}" if files else ""))
    # "models/x.toml" as in a checkout's README lines: the package's x.toml elsewhere
    names = [name, p.name] if p.parent.name == "models" else [name]
    for q in (models_dir() / n for n in names):
        if q.is_file():
            return q
        if not q.suffix and q.with_suffix(".toml").is_file():
            return q.with_suffix(".toml")
    raise ModelError(f"model file {name!r} not found (looked in . and {models_dir()})")
