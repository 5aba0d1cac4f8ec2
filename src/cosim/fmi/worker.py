"""Out-of-process FMUs: an FMU that crashes (segfault, abort) or hangs ends the run with a
message naming it, instead of taking the whole process down or blocking it for ever.

:class:`IsolatedFMU` is an :class:`~cosim.fmi.fmu.FMUComponent` whose FMU runs in a worker
process (``python -m cosim.fmi.worker``, talking over a socket pair with pickled
messages). The model description, ports, units, maps and parameters are read in this
process as for an in-process FMU; the worker instantiates the FMU from the same arguments.
Every call waits at most ``timeout`` seconds (default 60 s of wall time, far above any
sane step); a call that takes longer is a hang: the worker is killed. A worker that dies
(a signal, an exit) is a crash. Both raise :class:`cosim.errors.SimulationError` naming the
component, the FMU file, the call, the simulated time and the signal or exit code, which the
master turns into a ``failed`` run with the results so far written. The worker's folder
(the unpacked FMU) is made and removed by this process, also when the worker is killed.
Rollback states stay in the worker (a handle here). Inputs are sent with the step and the
outputs come back with it: one round trip of raw float64s per macro step (about 60 us).
"""

from __future__ import annotations

import os
import pickle
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import CosimError, SimulationError
from cosim.fmi.fmu import FMUComponent

DEFAULT_TIMEOUT = 60.0
_STEP = struct.Struct("=cdd?")  # fast step message: b"S", t, h, inputs follow
STARTUP = 30.0  # s, allowed on top of the timeout for the worker's start (Python, imports)


def _signal_name(code: int) -> str:
    if code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


class IsolatedFMU(FMUComponent):
    """An FMU in a worker process, with a per-call ``timeout`` (s). See the module
    docstring; the arguments are those of :class:`FMUComponent`."""

    def __init__(self, name: str, path: str | Path, parameters: dict[str, Any] | None = None,
                 timeout: float = DEFAULT_TIMEOUT, **kwargs: Any) -> None:
        super().__init__(name, path, parameters, **kwargs)
        if not timeout > 0:
            from cosim.errors import ModelError

            raise ModelError(f"{name}: timeout must be > 0 s, got {timeout}")
        self.timeout = float(timeout)
        self._kwargs = {k: v for k, v in kwargs.items() if v is not None}
        self._proc: subprocess.Popen[bytes] | None = None
        self._conn: Connection | None = None
        self._dir: Path | None = None
        self._inputs = np.zeros(len(self.inputs))
        self._dirty = False
        self._y = np.zeros(len(self.outputs))
        self._meta: dict[str, Any] = {}

    # the worker ---------------------------------------------------------
    def _start(self) -> None:
        self._dir = Path(tempfile.mkdtemp(prefix=f"cosim_{os.getpid()}_{self.name}_worker_"))
        parent, child = socket.socketpair()
        env = {**os.environ, "TMPDIR": str(self._dir)}
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "cosim.fmi.worker", str(child.fileno())],
            pass_fds=(child.fileno(),), env=env, stdin=subprocess.DEVNULL,
            start_new_session=True)  # fmt: skip
        child.close()
        self._conn = Connection(parent.detach())

    def _roundtrip(self, payload: bytes, op: str, t: float | None, extra: float) -> bytes:
        """Send one message, wait at most ``timeout + extra`` s for the reply."""
        if self._conn is None:
            raise SimulationError(f"{self.name}: FMU {self.path.name} worker is not running "
                                  f"({op} before setup or after a failure)")  # fmt: skip
        when = f" at t = {self._t if t is None else t:.9g} s"
        try:
            self._conn.send_bytes(payload)
            if not self._conn.poll(self.timeout + extra):
                self._kill()
                raise SimulationError(
                    f"{self.name}: FMU {self.path.name} hung: {op}{when} did not return "
                    f"within {self.timeout + extra:g} s (the worker was killed; set a larger "
                    "'timeout' if the FMU is just slow)")  # fmt: skip
            return self._conn.recv_bytes()
        except (EOFError, OSError, BrokenPipeError):
            code = self._reap()
            raise SimulationError(f"{self.name}: FMU {self.path.name} crashed in {op}{when} "
                                  f"({_signal_name(code)}); the worker process died") from None
        except BaseException:  # Ctrl-C while waiting: the worker's reply is lost, end it
            self._kill()
            raise

    @staticmethod
    def _reply(msg: bytes) -> Any:
        status, value = pickle.loads(msg)
        if status == "ok":
            return value
        if status == "discard":
            return False
        raise value

    def _call(self, op: str, *args: Any, t: float | None = None, extra: float = 0.0) -> Any:
        return self._reply(self._roundtrip(pickle.dumps((op, args)), op, t, extra))

    def _reap(self) -> int:
        proc, self._proc = self._proc, None
        code = 0
        if proc is not None:
            try:
                code = proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
        self._close()
        return code

    def _kill(self) -> None:
        if self._proc is not None:
            try:
                os.killpg(self._proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                self._proc.kill()
        self._reap()

    def _close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    # the component ------------------------------------------------------
    def setup(self, t0: float) -> None:
        self.terminate()
        self._start()
        self._t = t0
        self._call("init", str(self.path), self.name, self._kwargs, dict(self.parameters), t0,
                   extra=STARTUP)
        self._inputs = np.array([p.start for p in self.inputs], dtype=float)
        self._y = np.asarray(self._call("get_outputs"), dtype=float)
        self._dirty = False

    def set_inputs(self, values: np.ndarray) -> None:
        self._inputs = np.array(values, dtype=float)
        self._dirty = True

    def set_input_derivatives(self, values: np.ndarray, order: int = 1) -> None:
        self._call("set_input_derivatives", np.array(values, dtype=float), order)

    def output_rates(self, indices: np.ndarray) -> np.ndarray:
        if self._dirty:
            self._flush()
        return np.asarray(self._call("output_rates", np.array(indices)), dtype=float)

    def _flush(self) -> None:
        self._y = np.asarray(self._call("set_get", self._inputs), dtype=float)
        self._dirty = False

    def do_step(self, t: float, h: float) -> bool:
        """One round trip of raw bytes: ``S``, t, h, the inputs; ``O`` and the outputs back
        (``D``: discarded; else a pickled error)."""
        head = _STEP.pack(b"S", t, h, self._dirty)
        msg = self._roundtrip(head + (self._inputs.tobytes() if self._dirty else b""),
                              "step", t, 0.0)  # fmt: skip
        self._dirty = False
        if msg[:1] == b"O":
            self._y = np.frombuffer(msg, dtype=float, offset=8).copy()
            self._t = t + h
            return True
        if msg[:1] == b"D":
            return False
        return self._reply(msg)

    def get_outputs(self) -> np.ndarray:
        if self._dirty:
            self._flush()
        return self._y.copy()

    def fast_step(self, y: np.ndarray, off: int) -> tuple[Any, np.ndarray] | None:
        return None

    def get_state(self) -> Any:
        if not self.can_get_set_state:
            return super().get_state()
        if self._dirty:
            self._flush()
        return self._call("get_state"), self._t, self._y.copy()

    def set_state(self, state: Any) -> None:
        if not self.can_get_set_state:
            super().set_state(state)
        self._call("set_state", state[0])
        self._t, self._y, self._dirty = state[1], state[2].copy(), False

    def free_state(self, state: Any) -> None:
        if self._conn is not None:
            self._call("free_state", state[0])

    def terminate(self) -> None:
        if self._conn is not None:
            try:
                self._meta = self._call("metadata")
                self._call("exit")
            except (SimulationError, CosimError):
                pass
        self._reap()

    def metadata(self) -> dict[str, Any]:
        if self._conn is not None:
            try:
                self._meta = self._call("metadata")
            except (SimulationError, CosimError):
                pass
        return {**super().metadata(), **self._meta, "isolated": True,
                "timeout_s": self.timeout}  # fmt: skip


# the worker process ------------------------------------------------------------
def _serve(conn: Connection) -> None:
    comp: FMUComponent | None = None
    states: dict[int, Any] = {}
    while True:
        try:
            msg = conn.recv_bytes()
        except (EOFError, OSError):
            break
        op = "step"
        try:
            if msg[:1] == b"S":  # the step loop's fast path: raw float64s
                _, t, h, has_u = _STEP.unpack_from(msg)
                if has_u:
                    comp.set_inputs(np.frombuffer(msg, dtype=float, offset=_STEP.size))
                if comp.do_step(t, h):
                    conn.send_bytes(b"O" + bytes(7) + np.ascontiguousarray(
                        comp.get_outputs(), dtype=float).tobytes())  # fmt: skip
                else:
                    conn.send_bytes(b"D")
                continue
            op, args = pickle.loads(msg)
            if op == "init":
                path, name, kwargs, params, t0 = args
                comp = FMUComponent(name, path, **kwargs)
                comp.parameters.update(params)
                comp.setup(t0)
                value: Any = None
            elif comp is None:
                raise SimulationError(f"worker: {op} before init")
            elif op == "set_get":
                comp.set_inputs(args[0])
                value = comp.get_outputs()
            elif op == "get_outputs":
                value = comp.get_outputs()
            elif op == "output_rates":
                value = comp.output_rates(args[0])
            elif op == "set_input_derivatives":
                value = comp.set_input_derivatives(*args)
            elif op == "get_state":
                s = comp.get_state()
                value = id(s)
                states[value] = s
            elif op == "set_state":
                comp.set_state(states[args[0]])
                value = None
            elif op == "free_state":
                s = states.pop(args[0], None)
                if s is not None:
                    comp.free_state(s)
                value = None
            elif op == "metadata":
                value = {k: v for k, v in comp.metadata().items()
                         if k in ("slope", "settle", "messages", "integrator")}
            elif op == "exit":
                comp.terminate()
                conn.send_bytes(pickle.dumps(("ok", None)))
                break
            else:
                raise SimulationError(f"worker: unknown call {op!r}")
            conn.send_bytes(pickle.dumps(("ok", value)))
        except Exception as exc:  # noqa: BLE001 - passed on to the parent, which raises it
            try:
                pickle.loads(pickle.dumps(exc))
            except Exception:  # noqa: BLE001
                exc = SimulationError(str(exc))
            conn.send_bytes(pickle.dumps(("error", exc)))
    if comp is not None:
        comp.terminate()


def _die_with_parent() -> None:
    """Linux: the worker gets SIGKILL when its parent dies (a hang cannot outlive it)."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def main(argv: list[str] | None = None) -> None:
    """Entry point of the worker: ``python -m cosim.fmi.worker FD``."""
    argv = sys.argv[1:] if argv is None else argv
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _die_with_parent()
    conn = Connection(int(argv[0]))
    try:
        _serve(conn)
    finally:
        conn.close()


if __name__ == "__main__":
    main()
