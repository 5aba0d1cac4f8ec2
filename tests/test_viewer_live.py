"""``cosim run --realtime``: a 20 s run paced to wall-clock time, streamed to the
live page in headless Chromium, paused and resumed from the page."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from viewer_browser import chromium, open_page

STOP = 20.0  # s of simulated time (the page may take seconds to connect on a busy machine)
PAUSE = 1.0  # s the page holds the run


@pytest.fixture(scope="module")
def browser():
    yield from chromium()


@pytest.mark.timeout(300)
def test_realtime_run_streams_at_wall_clock_speed_and_pauses(browser, tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[1] / "src"),
                                                        os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim", "run", "--fidelity", "kinematic", "--realtime",
         "--port", "0", "--no-open", "-q", "--set", f"simulation.stop_time={STOP}",
         "--out", str(tmp_path / "run")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stderr.readline()
        url = re.search(r"live view at (http://127\.0\.0\.1:\d+/)", line)
        assert url, line
        page = open_page(browser, url.group(1))
        assert "live" in page.inner_text("#live-state")
        page.wait_for_function("cosim.duration() > 3.0", timeout=30000)
        page.click("#run-pause")
        page.wait_for_function("document.getElementById('run-pause').textContent "
                               "=== 'resume run'", timeout=5000)
        t_paused = page.evaluate("cosim.duration()")
        time.sleep(PAUSE)
        t_held = page.evaluate("cosim.duration()")
        page.click("#run-pause")
        page.wait_for_function("document.getElementById('live-state').textContent "
                               "=== 'run ended'", timeout=30000)
        received = np.array(page.evaluate("cosim.received"))
        clicks = page.evaluate("cosim.runControl")
        names = page.evaluate("cosim.objects()")
        assert page.errors == []
        assert all(u.startswith((url.group(1), "blob:")) for u in page.requests)
        page.close()
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 5, err  # incomplete: 20 s is not the whole mission
    assert "body:main" in names and "head" in names
    # held while paused: the frames stopped where the page paused the run
    assert t_held - t_paused < 0.2
    # the page received states throughout: every 0.04 s of simulated time up to the stop
    t, wall = received[:, 0], received[:, 1] / 1000.0
    assert t[0] < 0.5 and t[-1] == pytest.approx(STOP, abs=0.05)
    assert np.diff(t).max() < 0.1
    # the pacer's own account: STOP s in STOP s of wall (pause excluded) within 5 %
    m = re.search(r"real time: ([\d.]+) s simulated in ([\d.]+) s wall .* paused ([\d.]+) s",
                  err)
    assert m, err
    sim, w, paused = map(float, m.groups())
    assert sim == pytest.approx(STOP, abs=0.01) and w == pytest.approx(STOP, rel=0.05)
    assert [c[0] for c in clicks] == ["/pause", "/resume"]
    held = (clicks[1][1] - clicks[0][1]) / 1000.0  # s between the page's two requests
    assert paused == pytest.approx(held, abs=0.3) and paused >= PAUSE
    # ... and the page's: arrival time against simulated time, the pause taken out from
    # the frame where the page paused the run
    wall = wall - np.where(t > t_paused + 0.02, paused, 0.0)
    # after the page had connected: the frames sent before came as one backlog, up to
    # 1.5-2 s of simulated time when the page's scene takes long to build (on a loaded machine
    # the page takes a second or more to read it: 3.4 s of backlog seen): live from the frame
    # where the lag first came down to its typical value
    lag = wall - t
    live = np.arange(len(t)) >= np.argmax(lag <= np.median(lag) + 0.25)
    # states kept coming: the page's lag behind simulated time stays within one band (a loaded
    # machine batches: a 1.17 s hold-up seen on a 2-core CI runner beside the other worker)
    lag = lag[live]
    assert np.ptp(lag) < 1.5
    span = (wall[-1] - wall[live][0]) / (t[-1] - t[live][0])
    # (the pacer's own account above holds 5 %; the page's arrival times also carry the
    # browser's scheduling on a busy machine: 0.92-0.95 seen in a full suite run)
    assert span == pytest.approx(1.0, abs=0.1)
