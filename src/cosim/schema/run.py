"""Tables shared by the scenario and the system files: the watchdog's thresholds."""

from __future__ import annotations

from cosim.schema.core import boolean, number, string, table

#: ``[watchdog]``: the run-time checks (keys as :class:`cosim.master.watchdog.WatchdogOptions`)
WATCHDOG = table({
    "enabled": boolean("run the checks at all", True),
    "on_unstable": string("at the first trip: stop the run, or warn and go on",
                          enum=("stop", "warn"), default="stop"),
    "window": number("1", "macro steps between checks and of the oscillation window (at "
                     "most)", ge=3, integer=True, default=64),
    "window_time": number("s", "longest oscillation window", gt=0.0, default=0.128),
    "energy_rtol": number("1", "coupling-energy error allowed, relative to the gross bond "
                          "work", ge=0.0, default=0.5),
    "energy_signed_rtol": number("1", "signed energy residual allowed, relative", ge=0.0,
                                 default=0.01),
    "energy_atol": number("J", "absolute energy allowance", ge=0.0, default=100.0),
    "energy_min_time": number("s", "time before the energy check starts", ge=0.0,
                              default=0.5),
    "p_min": number("Pa", "lowest chamber pressure allowed (gauge)", default=-1.0e5),
    "relief_margin": number("1", "pressure above p_relief allowed, relative", ge=0.0,
                            default=0.1),
    "pressure_steps": number("1", "macro steps out of the pressure bounds allowed in a "
                             "pressure window", ge=0, integer=True, default=5),
    "pressure_window": number("1", "macro steps of the pressure window", ge=1, integer=True,
                              default=50),
    "oscillation_limit": number("1", "mean second difference over a window / signal scale",
                                ge=0.0, default=0.4),
    "oscillation_roughness": number("1", "roughness above which a window oscillates",
                                    ge=0.0, default=0.8),
    "oscillation_windows": number("1", "consecutive oscillating windows that trip", ge=1,
                                  integer=True, default=2),
    "oscillation_floor": table({}, "smallest signal scale per unit (below it a signal is "
                               "quiet), e.g. { N = 1e3, \"m/s\" = 0.05 }",
                               values=number("(the unit)", "scale", ge=0.0)),
}, "run-time checks of the coupling (cosim.master.watchdog)")
