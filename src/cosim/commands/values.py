"""The command line's option values: numbers (seconds, rates) and counts that must be
positive, a frame size, a port, and the ``--set key=value`` overrides of a scenario. A bad
value is one line naming it, its unit and the fix (exit 2)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from cosim.errors import CosimError


def positive_number(unit: str, example: str) -> Callable[[str], float]:
    """An option type: a finite number > 0 in ``unit`` ("s", "Hz", "frames/s", ...), its
    message naming the unit and ``example``."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number; give {unit}, e.g. "
                                             f"{example}") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{text} must be a number > 0 ({unit}), e.g. "
                                             f"{example}")
        return v

    return parse


#: an option value in seconds (a step, a stop time)
positive_float = positive_number("s", "0.01")


def positive_int(text: str) -> int:
    """An option value that must be a whole number >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number; e.g. 2") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text} must be at least 1, e.g. 2")
    return v


def parse_value(text: str) -> object:
    """A ``--set`` value: a number or TOML-like literal where possible, else the string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def set_overrides(items: list[str]) -> dict[str, object]:
    """``--set key=value`` items as scenario overrides (values checked by the scenario)."""
    overrides = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise CosimError(f"--set {item!r} must be written key=value, e.g. "
                             "--set control.vel=0.8")
        overrides[key.strip()] = parse_value(value.strip())
    return overrides


def frame_size(text: str) -> tuple[int, int]:
    """A ``--size`` value WIDTHxHEIGHT in pixels."""
    w, x, h = text.lower().partition("x")
    try:
        size = (int(w), int(h))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT, e.g. 1280x720") from None
    if not x or min(size) < 64 or max(size) > 7680:
        raise argparse.ArgumentTypeError(f"{text} must be WIDTHxHEIGHT, 64..7680 pixels each")
    return size


def port_number(text: str) -> int:
    """A ``--port`` value: 0 (a free port) .. 65535."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number; e.g. 8765") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{text} must be 0 (a free port) .. 65535")
    return v
