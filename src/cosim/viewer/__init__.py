"""cosim.viewer: the paper's real-time 3D view of a boom run.

- :mod:`~cosim.viewer.run_folder`: read a run folder (run.json, signals.csv, events.json)
  and find the machine and stand files it used;
- :mod:`~cosim.viewer.scene`: the scene as data: body boxes, pins, cylinders, head, trees,
  and per-frame poses from the forward kinematics of the recorded joints;
- :mod:`~cosim.viewer.replay`: a run folder's scene, decimated for the page;
- :mod:`~cosim.viewer.page`: the self-contained HTML page (three.js inlined, no request to
  any host);
- :mod:`~cosim.viewer.live`: ``cosim run --realtime``: wall-clock pacing, pause and resume,
  and the state streamed to the same page (Server-Sent Events from a local server);
- :mod:`~cosim.viewer.video`: the page rendered frame by frame in headless Chromium and
  encoded to MP4 (imageio + ffmpeg), and stills.
"""
