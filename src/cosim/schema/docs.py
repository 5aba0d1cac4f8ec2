"""The reference pages of the input files (``docs/schema-<kind>.md``), written from the
schemas: every key with its type, unit, range, default and meaning.

Regenerate after changing a schema: ``python -m cosim.schema.docs docs`` (a test checks
that the pages in docs/ match the schemas)."""

from __future__ import annotations

import sys
from pathlib import Path

from cosim.schema.core import Schema
from cosim.schema.kinds import MODULES, kind

TITLES = {"scenario": "Scenario file", "machine": "Machine file", "stand": "Stand file",
          "hydraulics": "Hydraulics file", "system": "System file", "study": "Study file",
          "portmap": "Port map file"}


#: checks beyond the schema that ``cosim check`` and ``cosim run`` make on a kind
NOTES = {"scenario": ["The machine, stand and hydraulics files that [machine] names are "
                      "valid (`cosim check`, `cosim run`).",
                      "Drag and move targets (in the chassis frame {0}, also on a moving "
                      "harvester) lie within the boom's longest reach from the slew axis, the "
                      "sum of its link lengths and the full extension (`cosim check`, `cosim "
                      "run`)."]}


def _type(s: Schema) -> str:
    t = s.get("type", "any")
    if t == "array":
        n = s.get("minItems")
        size = f"{n} " if n is not None and n == s.get("maxItems") else ""
        item = s.get("items", {})
        inner = "tables" if item.get("type") == "object" else f"{_type(item)}s"
        return f"list of {size}{inner}"
    if t == "object":
        return "table"
    return {"number": "number", "integer": "integer", "boolean": "true/false",
            "string": "string"}.get(t, t)


def _range(s: Schema) -> str:
    if "enum" in s:
        return ", ".join(f"`{v}`" if not isinstance(v, str) else f'`"{v}"`' for v in s["enum"])
    if "const" in s:
        return f"`{s['const']}`"
    lo = (f"> {s['exclusiveMinimum']:g}" if "exclusiveMinimum" in s else
          f">= {s['minimum']:g}" if "minimum" in s else "")
    hi = (f"<= {s['maximum']:g}" if "maximum" in s else
          f"< {s['exclusiveMaximum']:g}" if "exclusiveMaximum" in s else "")
    return ", ".join(x for x in (lo, hi) if x)


def _default(s: Schema) -> str:
    if "default" not in s:
        return ""
    d = s["default"]
    if isinstance(d, float):
        return f"`{d:g}`"
    return f"`{str(d).lower() if isinstance(d, bool) else d!r}`".replace("'", '"')


def _rows(s: Schema, prefix: str, out: list[str], required: set[str],
          seen: dict[int, str]) -> None:
    """Table rows of the keys of ``s``; a table whose keys ``seen`` holds (by identity)
    refers to the first one listed."""
    for key, sub in s.get("properties", {}).items():
        name = f"{prefix}.{key}" if prefix else key
        if sub.get("type") == "object" and sub.get("properties"):
            same = seen.setdefault(id(sub["properties"]), name)
            ref = f" (the keys of [{same}])" if same != name else ""
            out.append(f"| **[{name}]** | table | | | | {sub.get('description', '')}{ref} |")
            if not ref:
                _rows(sub, name, out, set(sub.get("required", [])), seen)
            continue
        item = sub.get("items", {})
        if sub.get("type") == "array" and item.get("type") == "object":
            out.append(f"| **[[{name}]]** | list of tables | | | | "
                       f"{sub.get('description', '')} |")
            _rows(item, name, out, set(item.get("required", [])), seen)
            continue
        values = sub.get("additionalProperties")
        if sub.get("type") == "object" and isinstance(values, dict) and values.get(
                "properties"):
            names = sub.get("propertyNames", {}).get("enum")
            same = seen.setdefault(id(values["properties"]), f"{name}.<name>")
            ref = f" (the keys of [{same}])" if same != f"{name}.<name>" else ""
            out.append(f"| **[{name}.&lt;name&gt;]** | tables | | "
                       f"{', '.join(names) if names else 'any name'} | | "
                       f"{sub.get('description', '')}{ref} |")
            if not ref:
                _rows(values, f"{name}.<name>", out, set(values.get("required", [])), seen)
            continue
        need = " (required)" if key in required else ""
        out.append(f"| `{name}` | {_type(sub)} | {sub.get('unit', '')} | {_range(sub)} | "
                   f"{_default(sub)} | {sub.get('description', '')}{need} |")


def page(name: str) -> str:
    """The markdown page of file kind ``name``."""
    k = kind(name)
    head = sys.modules[f"cosim.schema.{MODULES[name]}"].__doc__ or ""
    lines = [f"# {TITLES[name]}", "", " ".join(head.split()), "",
             f"Examples: {k.example}. Check a file without running it: "
             f"`cosim check FILE` (or `--kind {name}`).", "",
             "Units are SI. A key not listed here is refused (with the closest known key); "
             "numbers must be finite and `true`/`false` are never numbers. Generated from "
             f"`cosim.schema.{MODULES[name]}`.", "",
             "| key | type | unit | valid | default | meaning |",
             "|---|---|---|---|---|---|"]
    rows: list[str] = []
    _rows(k.schema, "", rows, set(k.schema.get("required", [])), {})
    checks = [" ".join((c.__doc__ or "").split()) for c in k.checks if c.__doc__]
    checks += NOTES.get(name, [])
    tail = ["", "Checked beyond the single values:", *(f"- {c}" for c in checks)] \
        if checks else []
    return "\n".join(lines + rows + tail) + "\n"


def write(folder: str | Path) -> list[Path]:
    """Write every kind's page into ``folder``; the paths."""
    paths = []
    for name in MODULES:
        p = Path(folder) / f"schema-{name}.md"
        p.write_text(page(name))
        paths.append(p)
    return paths


if __name__ == "__main__":
    for p in write(sys.argv[1] if len(sys.argv) > 1 else "docs"):
        print(p)
