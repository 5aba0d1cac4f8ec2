"""One mechanism for every input file: a JSON Schema (checked by ``jsonschema``) per file
kind, the errors turned into one line each naming the key, its value and the fix.

A schema is built from the helpers below (:func:`number`, :func:`table`, ...); each value's
schema carries its ``unit`` and ``description`` beside the JSON Schema keywords, which
:mod:`cosim.schema.docs` turns into the reference pages of ``docs/``. Numbers must be
finite (``nan`` and ``inf`` are refused); ``true``/``false`` are never numbers and numbers
never booleans. An unknown key is refused with the closest known keys (``difflib``).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import jsonschema

from cosim.errors import ModelError

Schema = dict[str, Any]
Overridden = Iterable[str] | Mapping[str, str]


def _is_number(_checker: object, x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _is_integer(_checker: object, x: object) -> bool:
    return _is_number(_checker, x) and float(x).is_integer()


_TYPES = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine_many(
    {"number": _is_number, "integer": _is_integer})
_Validator = jsonschema.validators.extend(jsonschema.Draft202012Validator, type_checker=_TYPES)


# -- building schemas -----------------------------------------------------------------------
def number(unit: str, description: str, *, gt: float | None = None, ge: float | None = None,
           le: float | None = None, lt: float | None = None, default: Any = None,
           integer: bool = False) -> Schema:
    """A finite number in ``unit`` (SI; "1" for none) with optional bounds."""
    s: Schema = {"type": "integer" if integer else "number", "unit": unit,
                 "description": description}
    for key, v in (("exclusiveMinimum", gt), ("minimum", ge), ("maximum", le),
                   ("exclusiveMaximum", lt)):
        if v is not None:
            s[key] = v
    if default is not None:
        s["default"] = default
    return s


def boolean(description: str, default: bool | None = None) -> Schema:
    """``true`` or ``false`` (never a word such as "no", never a number)."""
    s: Schema = {"type": "boolean", "description": description}
    return s if default is None else {**s, "default": default}


def string(description: str, *, enum: Sequence[str] | None = None,
           default: str | None = None) -> Schema:
    """A string, one of ``enum`` if given."""
    s: Schema = {"type": "string", "description": description}
    if enum is not None:
        s["enum"] = list(enum)
    return s if default is None else {**s, "default": default}


def vector(n: int | None, unit: str, description: str, item: Schema | None = None,
           min_items: int | None = None, default: Any = None) -> Schema:
    """A list of ``n`` numbers (any length for ``None``, at least ``min_items``)."""
    s: Schema = {"type": "array", "items": item or {"type": "number"}, "unit": unit,
                 "description": description}
    if n is not None:
        s["minItems"] = s["maxItems"] = n
    elif min_items is not None:
        s["minItems"] = min_items
    return s if default is None else {**s, "default": default}


def table(properties: dict[str, Schema], description: str = "", *,
          required: Iterable[str] = (), values: Schema | None = None,
          names: Sequence[str] | None = None) -> Schema:
    """A TOML table with the keys ``properties`` (any other key is an error), or, with
    ``values``, any key (one of ``names`` if given) whose value follows ``values``."""
    s: Schema = {"type": "object", "description": description, "properties": properties}
    if values is not None:
        s["additionalProperties"] = values
        if names is not None:
            s["propertyNames"] = {"enum": list(names)}
    else:
        s["additionalProperties"] = False
    req = list(required)
    return {**s, "required": req} if req else s


# -- a file kind -----------------------------------------------------------------------------
#: a physical-sense check: (the parsed file, where) -> error lines; ``where(key)`` names
#: the value of a dotted ``key`` as the user gave it (the file, or ``--set key=value``),
#: ``where("")`` the file
Where = Callable[[str], str]
Check = Callable[[dict[str, Any], Where], list[str]]


@dataclass(frozen=True)
class Kind:
    """A kind of input file: its ``schema`` and the physical-sense ``checks`` run once the
    schema holds (each returns its error lines); ``what`` names the file in messages,
    ``example`` the shipped files of the kind."""

    name: str
    what: str
    schema: Schema
    checks: tuple[Check, ...] = ()
    example: str = ""

    def errors(self, data: Any, where: str, overridden: Overridden = ()) -> list[str]:
        """Every error of ``data`` (the parsed file) as one line each; none: valid.
        ``overridden``: the dotted keys set on the command line (their errors name the
        option): ``--set key=value``, or a mapping key -> option (``{"simulation.stop_time":
        "--stop"}``)."""
        over = options(overridden)
        found = sorted(_Validator(self.schema).iter_errors(data),
                       key=lambda e: [str(p) for p in e.absolute_path])
        lines = list(dict.fromkeys(_message(e, where, over) for e in found))
        if lines:
            return lines

        def src(key: str) -> str:
            return _source(key, lookup(data, key), where, over)

        return [line for check in self.checks for line in check(data, src)]

    def validate(self, data: Any, where: str, overridden: Overridden = ()) -> None:
        """:class:`ModelError` with the first error of :meth:`errors`."""
        errors = self.errors(data, where, overridden)
        if errors:
            raise ModelError(errors[0])


def lookup(data: Any, key: str) -> Any:
    """The value at dotted ``key`` of nested tables (``None`` where there is none)."""
    for part in key.split(".") if key else []:
        data = data.get(part) if isinstance(data, dict) else None
    return data


# -- messages --------------------------------------------------------------------------------
def dotted(path: Iterable[Any]) -> str:
    """A key path as written in messages: ``control.vel``, ``phase #3.to``."""
    text = ""
    for p in path:
        text += f" #{p + 1}" if isinstance(p, int) else (f".{p}" if text else str(p))
    return text


def suggest(word: str, known: Iterable[str]) -> str:
    """``; did you mean 'x'?`` for the closest known words, or the known words."""
    known = sorted(known)
    close = difflib.get_close_matches(word, known, n=2, cutoff=0.6) or [
        k for k in known if len(k) > 1 and (word.startswith(k) or k.startswith(word))][:2]
    if close:
        return "; did you mean " + " or ".join(repr(c) for c in close) + "?"
    return f"; known: {', '.join(known)}" if known else ""


def _literal(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, dict):
        return "a table"
    return repr(v) if not isinstance(v, float) else f"{v:g}"


def options(overridden: Overridden) -> dict[str, str]:
    """Dotted key -> the option that set it (``--set key=``; ``--step`` for the step)."""
    if isinstance(overridden, Mapping):
        return dict(overridden)
    return {k: "--step" if k == "simulation.step" else f"--set {k}=" for k in overridden}


def _source(path: str, value: Any, where: str, overridden: dict[str, str]) -> str:
    """Where a value came from: ``--set key=value``, ``--stop 5`` or ``file: key = value``."""
    for key, option in overridden.items():
        if path == key or path.startswith((key + ".", key + " #")):
            text = value if isinstance(value, str) else _literal(value)
            text = text if path == key else f"... ({path} = {_literal(value)})"
            return f"{option}{text}" if option.endswith("=") else f"{option} {text}"
    return f"{where}: {path} = {_literal(value)}" if path else where


def _bounds(s: Schema, key: str) -> str:
    unit = f" {s['unit']}" if s.get("unit") not in (None, "1") else ""
    lo = (f"{s['exclusiveMinimum']:g} < " if "exclusiveMinimum" in s else
          f"{s['minimum']:g} <= " if "minimum" in s else "")
    hi = (f" <= {s['maximum']:g}" if "maximum" in s else
          f" < {s['exclusiveMaximum']:g}" if "exclusiveMaximum" in s else "")
    return f"{lo}{key}{hi}{unit}"


def _example(s: Schema) -> str:
    if "default" in s:
        return _literal(s["default"])
    lo = s.get("exclusiveMinimum", s.get("minimum", 0.0))
    hi = s.get("maximum", s.get("exclusiveMaximum", lo + 1.0))
    lo = max(lo, 0.0) if hi > 0 else lo
    return f"{lo + (hi - lo) / 4:.2g}"


def _message(e: jsonschema.ValidationError, where: str, overridden: dict[str, str]) -> str:
    """One line for a schema error: where the value came from, what is wrong, the fix."""
    path = dotted(e.absolute_path)
    s, v = e.schema if isinstance(e.schema, dict) else {}, e.instance
    src = _source(path, v, where, overridden)
    key = path or "the file"
    if e.validator == "additionalProperties":
        props = s.get("properties", {})
        extra = sorted(k for k in v if k not in props)
        bad = extra[0]
        full = f"{path}.{bad}" if path else bad
        head = _source(full, v[bad], where, overridden) if any(
            full == k for k in overridden) else f"{where}: {full}"
        table = f"[{path}]" if path else "the top level"
        return f"{head}: unknown key {bad!r} in {table}{suggest(bad, props)}"
    if e.validator == "oneOf":  # exactly one of some keys
        keys = [c["required"][0] for c in e.validator_value if "required" in c]
        return f"{where}: [{path}] needs exactly one of {', '.join(keys)}"
    if e.validator == "required":
        missing = e.validator_value if isinstance(e.validator_value, list) else []
        need = [m for m in missing if m not in v] or missing
        props = s.get("properties", {})
        units = ", ".join(f"{m} ({props[m]['unit']})" if props.get(m, {}).get("unit") else m
                          for m in need)
        return f"{where}: [{path or 'top level'}] lacks {units}; add it"
    if e.validator == "type":
        return f"{src}: {_wrong_type(e.validator_value, s, key)}"
    if e.validator in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        return f"{src}: out of range; valid: {_bounds(s, key)}"
    if e.validator == "enum" and "propertyNames" in e.absolute_schema_path:
        return (f"{where}: {path}.{v}: unknown name {v!r} in [{path}]"
                f"{suggest(str(v), e.validator_value)}")
    if e.validator in ("enum", "const"):
        options = e.validator_value if e.validator == "enum" else [e.validator_value]
        near = suggest(str(v), [str(o) for o in options]) if isinstance(v, str) else ""
        return (f"{src}: use one of {', '.join(_literal(o) for o in options)}"
                f"{near if 'did you' in near else ''}")
    if e.validator in ("minItems", "maxItems"):
        n, m = s.get("minItems"), s.get("maxItems")
        size = f"{n}" if n == m else f"at least {n}" if m is None else f"{n} to {m}"
        unit = f" ({s['unit']})" if s.get("unit") else ""
        return f"{src}: needs {size} entries{unit}, got {len(v)}"
    return f"{src}: {e.message}"


def _wrong_type(want: str, s: Schema, key: str) -> str:
    """What a value of the wrong type should be."""
    unit = f" in {s['unit']}" if s.get("unit") not in (None, "1") else ""
    if want == "object":
        keys = sorted(s.get("properties", {}))
        more = ", ..." if len(keys) > 4 else ""
        hint = f"; set one of its keys ({', '.join(keys[:4])}{more}), e.g. {key}.{keys[0]}" \
            if keys else ""
        return f"{key} is a table, not a value{hint}"
    if want == "boolean":
        return "needs true or false (a TOML boolean, no quotes)"
    if want in ("number", "integer"):
        kind = "a whole number" if want == "integer" else "a finite number"
        return f"needs {kind}{unit} ({_bounds(s, key)}), e.g. {_example(s)}"
    if want == "array":
        n = s.get("minItems")
        size = f"{n} " if n is not None and n == s.get("maxItems") else ""
        return f"needs a list of {size}values{unit}, e.g. [...]"
    if want == "string":
        return "needs a string in quotes, e.g. \"...\""
    return f"needs a {want}"
