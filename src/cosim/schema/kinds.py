"""The file kinds of :mod:`cosim.schema`: each kind's module, the kind a loader names, and
a file's kind told from its top-level tables."""

from __future__ import annotations

import importlib
from typing import Any

from cosim.errors import ModelError
from cosim.schema.core import Kind

#: file kinds -> their module in cosim.schema
MODULES = {"scenario": "scenario", "machine": "machine", "stand": "stand",
           "hydraulics": "hydraulics", "system": "system", "study": "study",
           "portmap": "portmap"}
#: the ``what`` of :func:`cosim.paths.load_toml` -> the kind it names
_WHAT = {"scenario": "scenario", "machine file": "machine", "stand file": "stand",
         "hydraulics file": "hydraulics", "system file": "system", "sweep file": "study",
         "port map file": "portmap"}
#: top-level tables that tell a file's kind, in order of precedence
_MARKS = (("phase", "scenario"), ("components", "system"), ("kinematics", "machine"),
          ("mechanics", "machine"), ("actuator", "hydraulics"), ("tree", "stand"),
          ("parameters", "study"), ("study", "study"), ("sweep", "study"),
          ("common", "hydraulics"), ("initial", "scenario"), ("control", "scenario"),
          ("port_map", "portmap"))


def kind(name: str) -> Kind:
    """The :class:`Kind` called ``name`` (a key of :data:`MODULES`)."""
    return importlib.import_module(f"cosim.schema.{MODULES[name]}").KIND


def kind_of_what(what: str) -> Kind | None:
    """The kind a loader's ``what`` ("machine file", ...) names, if any."""
    name = _WHAT.get(what)
    return kind(name) if name else None


def detect(data: dict[str, Any], where: str) -> str:
    """The kind of a parsed file, from its top-level tables."""
    for mark, name in _MARKS:
        if mark in data:
            return name
    raise ModelError(f"{where}: cannot tell what kind of file this is (no [[phase]], "
                     "[components], [kinematics], [actuator.*], [[tree]], [parameters] or "
                     "[port_map]); "
                     f"give --kind ({', '.join(MODULES)})")


def other_kind(data: dict[str, Any], where: str, want: Kind) -> str | None:
    """The line for a file whose tables tell another kind than ``want`` (a machine file
    given as the scenario), naming both and an example of ``want``; None otherwise."""
    found = next((name for mark, name in _MARKS if mark in data), None)
    if found is None or found == want.name:
        return None
    return (f"{where} is a {kind(found).what}, not a {want.what}; give a {want.what} (such as "
            f"{want.example})")
