"""The viewer page: one self-contained HTML file (three.js, the viewer's script and style
and the scene data inlined), so it opens from disk with no request to any host. three.js
is the unmodified distribution build shipped in ``assets/`` (MIT licence,
``assets/LICENSE-three.txt``); an inline module imports it from a Blob of its text."""

from __future__ import annotations

import json
import os
import sys
from importlib import resources
from pathlib import Path
from typing import Any

#: the three.js release shipped in assets/ (npm package "three")
THREE_VERSION = "0.170.0"


def _asset(name: str) -> str:
    return resources.files("cosim.viewer").joinpath("assets", name).read_text(encoding="utf-8")


def _script_safe(text: str) -> str:
    """Text that cannot end the ``<script>`` element it is inlined into."""
    return text.replace("</", "<\\/")


def page_html(data: dict[str, Any], live: dict[str, str] | None = None) -> str:
    """The page of scene ``data`` (:func:`cosim.viewer.replay.replay_scene`, or the static
    part of a live run with ``live`` naming the stream and pause/resume endpoints)."""
    payload = {**data, "live": live}
    three = _asset("three.module.min.js")
    if "</script" in three.lower():  # cannot happen with the shipped build; guard a swap
        raise ValueError("three.js build contains '</script' and cannot be inlined")
    title = f"cosim view: {data.get('meta', {}).get('folder', 'live run')}"
    return (_asset("page.html")
            .replace("{{TITLE}}", title.replace("<", "&lt;"))
            .replace("{{CSS}}", _asset("viewer.css"))
            .replace("{{THREE_VERSION}}", THREE_VERSION)
            .replace("{{DATA}}", _script_safe(json.dumps(payload, separators=(",", ":"),
                                                         allow_nan=False)))
            .replace("{{APP}}", _script_safe(_asset("viewer.js") + "\n" + _asset("pip.js") + (
                "\n" + _asset("operator.js") if live and "input" in live else "")))
            .replace("{{THREE}}", three))


def write_page(data: dict[str, Any], path: str | Path) -> Path:
    """Write the replay page of ``data`` to ``path``; returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page_html(data), encoding="utf-8")
    return out


def open_in_browser(target: str) -> bool:
    """Open ``target`` (a URL or file URI) in the desktop's browser where one can show it: a
    terminal session with a display (or macOS, Windows); False where none was opened."""
    if not sys.stdout.isatty():
        return False
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return False
    import webbrowser

    return webbrowser.open(target)
