"""The component protocol: what the master knows about a co-simulation component.

An FMU, the Exudyn boom, the controller and the laser scanner are each one component.
Inputs and outputs are exchanged as numpy arrays in the order of :attr:`Component.inputs`
and :attr:`Component.outputs` (build index arrays once; no dicts inside the step loop).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

Causality = Literal["input", "output", "parameter"]


@dataclass(frozen=True)
class Port:
    """One scalar signal of a component.

    ``unit`` is a UCUM-like string ("m", "m/s", "N", "Pa", "rad", "1").
    ``depends_on`` (outputs only) names the inputs with direct feedthrough to this
    output; ``None`` means unknown (the master then assumes feedthrough on all inputs).
    ``nominal`` (SI, optional): the signal's magnitude in use (as FMI's ``nominal``), e.g. an
    actuator's rated speed; the watchdog judges oscillations against it.
    """

    name: str
    causality: Causality
    unit: str = "1"
    description: str = ""
    start: float = 0.0
    depends_on: tuple[str, ...] | None = None
    nominal: float | None = None


class Component:
    """Base class of co-simulation components; subclasses override the step methods.

    Life cycle: ``setup(t0)`` once, then per macro step ``set_inputs`` -> ``do_step`` ->
    ``get_outputs``; ``terminate()`` at the end (also after a failure).
    """

    name: str
    inputs: list[Port]
    outputs: list[Port]
    parameters: dict[str, float]
    can_get_set_state: bool = False
    can_interpolate_inputs: bool = False
    #: highest order of :meth:`set_input_derivatives` it takes (FMI 2 FMUs: first)
    max_input_derivative_order: int = 1
    can_get_output_rates: bool = False
    can_vary_step: bool = True  # takes macro steps of any size (the adaptive step needs it)
    #: :meth:`evaluate_outputs` works: outputs for trial inputs at the present state
    can_evaluate_outputs: bool = False
    #: :meth:`set_force_law` works: a mechanics that follows a bond's force law in its steps
    can_take_force_laws: bool = False

    def __init__(self, name: str) -> None:
        self.name = name
        self.inputs = []
        self.outputs = []
        self.parameters = {}

    def setup(self, t0: float) -> None:
        """Initialise at start time ``t0`` (s) with the current parameters and inputs."""

    def set_inputs(self, values: np.ndarray) -> None:
        """Set all inputs, in the order of :attr:`inputs`, in SI units."""
        raise NotImplementedError

    def set_input_derivatives(self, values: np.ndarray, order: int = 1) -> None:
        """Time derivatives of the inputs over the coming step (only if
        :attr:`can_interpolate_inputs`); ``order`` 1 is d/dt in unit/s."""
        raise NotImplementedError(f"{self.name} cannot take input derivatives")

    def output_rates(self, indices: np.ndarray) -> np.ndarray:
        """d/dt (unit/s) of the outputs at ``indices`` now, at the current state with the
        inputs held (only if :attr:`can_get_output_rates`; FMI output derivatives)."""
        raise NotImplementedError(f"{self.name} cannot give output rates")

    def output_rate(self, output: int) -> Callable[[], float]:
        """``f()``: :meth:`output_rates` of the output at index ``output`` on plain floats
        (the master's force rates at every step; bound after :meth:`setup`)."""
        index = np.array([output], dtype=np.intp)
        return lambda: float(self.output_rates(index)[0])

    def evaluate_outputs(self, inputs: np.ndarray, values: np.ndarray,
                         outputs: np.ndarray) -> np.ndarray:
        """The outputs at indexes ``outputs`` at the present state (time and states as
        they are) with the inputs at indexes ``inputs`` set to ``values`` (SI), all other
        inputs as last set; the inputs are then as before (only if
        :attr:`can_evaluate_outputs`; FMI: set, get, set back, for outputs with direct
        feedthrough)."""
        raise NotImplementedError(f"{self.name} cannot evaluate its outputs at trial inputs")

    def trial_output(self, inputs: tuple[int, int], output: int,
                     ) -> Callable[[float, float], float]:
        """``f(a, b)``: the output at index ``output`` by :meth:`evaluate_outputs` with the
        inputs at indexes ``inputs`` set to ``a`` and ``b`` (SI), on plain floats (a force
        law F(s, s_dot) called at every solver step)."""
        ins, outs, trial = np.array(inputs, dtype=np.intp), np.array([output], np.intp), np.zeros(2)

        def value(a: float, b: float) -> float:
            trial[0], trial[1] = a, b
            return float(self.evaluate_outputs(ins, trial, outs)[0])
        return value

    def set_force_law(self, actuator: str,
                      law: Callable[[float, float], float] | None) -> None:
        """Actuator ``actuator``'s force F(s, s_dot) (N or N m; s in m or rad, s_dot in m/s
        or rad/s) as its hydraulics gives it at its present state, for the coming steps;
        None: only the linear interface model (only if :attr:`can_take_force_laws`)."""
        raise NotImplementedError(f"{self.name} cannot take force laws")

    def do_step(self, t: float, h: float) -> bool:
        """Advance from ``t`` to ``t + h`` (s). Return False to reject the step (discard);
        raise :class:`cosim.errors.SimulationError` on failure."""
        raise NotImplementedError

    def get_outputs(self) -> np.ndarray:
        """All outputs, in the order of :attr:`outputs`, in SI units."""
        raise NotImplementedError

    def next_event_time(self, t: float) -> float:
        """The first time (s) after ``t`` at which an output jumps or kinks (a scheduled
        switch): the adaptive step ends its steps there. Default: none (inf)."""
        return math.inf

    def get_state(self) -> Any:
        """An opaque snapshot for rollback (only if :attr:`can_get_set_state`)."""
        raise NotImplementedError(f"{self.name} cannot save its state")

    def set_state(self, state: Any) -> None:
        """Restore a snapshot from :meth:`get_state`."""
        raise NotImplementedError(f"{self.name} cannot restore its state")

    def fast_step(self, y: np.ndarray, off: int) -> tuple[Any, np.ndarray] | None:
        """Optional zero-copy fast path (fixed step, zero-order hold): write the outputs
        straight into ``y[off:off + len(outputs)]`` and return ``(step(t, h) -> bool,
        input array)``; the master fills the input array, then calls ``step``, which sets
        the inputs, steps and writes the outputs. Default None: the ordinary calls."""
        return None

    def free_state(self, state: Any) -> None:
        """Release a snapshot the master no longer needs (default: nothing to do)."""

    def terminate(self) -> None:
        """Release resources; safe to call more than once."""

    def metadata(self) -> dict[str, Any]:
        """Provenance for run.json (an FMU: file, hash, GUID, FMI version); default none."""
        return {}

    # helpers -------------------------------------------------------------
    def input_index(self, name: str) -> int:
        """Position of input ``name`` in the input array."""
        return _index(self, self.inputs, name, "input")

    def output_index(self, name: str) -> int:
        """Position of output ``name`` in the output array."""
        return _index(self, self.outputs, name, "output")


def _index(comp: Component, ports: list[Port], name: str, kind: str) -> int:
    for i, p in enumerate(ports):
        if p.name == name:
            return i
    from cosim.errors import ModelError

    known = ", ".join(p.name for p in ports) or "none"
    raise ModelError(f"component {comp.name!r} has no {kind} {name!r} (its {kind}s: {known})")
