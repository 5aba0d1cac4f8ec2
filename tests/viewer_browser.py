"""Headless Chromium for the viewer tests: the system's (Debian's chromium), driven by
playwright-python; skipped with the reason when it is absent, except in CI (which installs
it: there its absence fails the test)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from cosim.viewer.video import BrowserMissing, chromium_browser, find_chromium


def chromium() -> Iterator[Any]:
    """A launched browser (for a fixture): skip, or fail in CI, without Chromium."""
    try:
        find_chromium()
        import playwright  # noqa: F401
    except (BrowserMissing, ImportError) as exc:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the viewer's browser tests: {exc}")
        pytest.skip(f"no headless Chromium for the viewer tests: {exc}")
    with chromium_browser() as browser:
        yield browser


def kinematic_run(tmp_path_factory: pytest.TempPathFactory, name: str, stop: float) -> Path:
    """The default mission at kinematic fidelity to ``stop`` s (no plots), for the viewer to
    show: its run folder."""
    from cosim.mission import run_mission

    out = tmp_path_factory.mktemp(name) / "run"
    run_mission(out_dir=out, fidelity="kinematic", plots=False,
                overrides={"simulation.stop_time": stop})
    return out


def open_page(browser: Any, url: str, size: tuple[int, int] = (1280, 720),
              init_script: str | None = None) -> Any:
    """A page at ``url`` once the viewer is ready; ``page.errors`` (console errors and
    uncaught exceptions) and ``page.requests`` (every URL it asked for) are recorded;
    ``init_script`` runs in the page before its own scripts."""
    page = browser.new_page(viewport={"width": size[0], "height": size[1]})
    if init_script:
        page.add_init_script(init_script)
    page.errors, page.requests = [], []
    page.on("console", lambda m: page.errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    page.on("request", lambda r: page.requests.append(r.url))
    page.goto(url)
    page.wait_for_function("window.cosim && window.cosim.ready", timeout=30000)
    return page
