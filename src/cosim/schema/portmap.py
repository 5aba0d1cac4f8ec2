"""The port map file of ``cosim fmus check FILE.fmu --map MAP.toml``: a vendor cylinder
FMU's ``[port_map]`` and ``units`` as in an actuator table of the hydraulics file (our
ports and parameters, :func:`cosim.schema.hydraulics.our_names`), its ``parameters`` and the
``stroke`` of the standard test (:mod:`cosim.hydraulics.check`)."""

from __future__ import annotations

from cosim.schema.core import Kind, number, table
from cosim.schema.hydraulics import port_map_keys

SCHEMA = table({
    "stroke": number("m", "the cylinder's stroke, the test's range (default: the FMU's "
                     "stroke parameter through the map, else 0.5 m)", gt=0.0, le=20.0),
    **port_map_keys(),
    "parameters": table({}, "parameters sent to the FMU: its names (its units, or \"210 "
                        "bar\") or ours (SI)", values={}),
}, "a port map file")

KIND = Kind("portmap", "port map file", SCHEMA, example="the map of docs/fmi.md")
