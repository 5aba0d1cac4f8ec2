"""Run a design study's cases, locally in processes or on Dask, resumably.

:func:`run_sweep` calls a picklable ``run_case(case, out_dir) -> dict`` for each case of a
:class:`~cosim.studies.plans.Sweep` (a dict of dotted override names to values) in its own
folder ``case<i>/``. Each finished case writes its row to ``case<i>/case.json`` at once
(atomically: a temporary file renamed), so a study killed mid-way loses only the cases
that were running. A row carries the case's ``key``: the SHA-256 of its values and of the
model files it reads (``fingerprint``); rerunning the study skips every case whose folder
holds a row with the same key and a result (a ``failed`` case runs again). ``results.csv``
is rewritten (atomically) at most every second while cases finish, and at the end, so many
quick cases do not spend their time rewriting the table.

On the ``process`` executor each case runs in a process of its own (forked): a case whose
process dies (a segfault, the OOM killer) is retried once, then recorded ``failed`` with
the signal; a case past ``case_timeout`` is killed and recorded ``failed``. A case that
raises is recorded with its error. No case stops the others.

On ``dask`` the cases run where the scheduler sends them: every worker must see ``--out``
(made absolute here) on a shared file system, at the same path. With ``case_timeout``, each
case runs in a Python process of its own on its worker (:mod:`cosim.studies.child`; a Dask
worker cannot fork one), killed with what it started once past the limit and recorded
``failed``; the worker goes on with the next case.

Interrupted (Ctrl-C, SIGTERM, SIGHUP: :mod:`cosim.termination`), a study stops at once: the
cases not started are dropped, the running case processes get SIGTERM (each writes what it
computed into its folder; SIGKILL after a few seconds), ``results.csv`` is written for the
finished cases and the interruption is raised again; a rerun runs the rest.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import math
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.errors import CosimError, ModelError
from cosim.master.rows import NO_ROOM
from cosim.status import COMPLETED, FAILED, STATUSES, UNSTABLE, worst
from cosim.studies.plans import Sweep
from cosim.studies.worker import warm_up
from cosim.termination import SIGNALS

__all__ = ["Sweep", "SweepResult", "case_key", "check_dask", "run_sweep"]

RunCase = Callable[[dict[str, Any], Path], dict[str, Any]]
Fingerprint = Callable[[dict[str, Any]], dict[str, str]]
EXECUTORS = ("process", "thread", "serial", "dask")
TABLE_INTERVAL = 1.0  # s between rewrites of results.csv while cases finish


@dataclass
class SweepResult:
    """Rows of the results table (case values, metrics, ``status``, ``error``, ``wall_s``,
    ``folder``, ``key``); ``resumed``: how many were finished before this run."""

    rows: list[dict[str, Any]]
    path: Path
    resumed: int = 0

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Rows of the cases without a trustworthy result (status unstable or failed)."""
        return [r for r in self.rows if r["status"] in (UNSTABLE, FAILED)]

    @property
    def status(self) -> str:
        """The worst status of the cases (the sweep's exit code is its code)."""
        return worst([r["status"] for r in self.rows])

    def counts(self) -> dict[str, int]:
        """How many cases ended with each status."""
        out: dict[str, int] = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out


def case_key(case: dict[str, Any], files: dict[str, str] | None = None) -> str:
    """SHA-256 (hex) of a case's values and of its model files' digests ``files``."""
    text = json.dumps({"case": case, "files": files or {}}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` to ``path`` atomically (a killed writer leaves the old file or none)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    tmp.replace(path)


def _case_dir(out: str | Path, index: int) -> Path:
    return Path(out) / f"case{index:04d}"


def _row_head(index: int, case: dict[str, Any], key: str) -> dict[str, Any]:
    return {"case": index, **case, "folder": _case_dir("", index).name, "key": key}


def _run_one(run_case: RunCase, index: int, case: dict[str, Any], out_dir: str,
             key: str = "") -> dict[str, Any]:
    """Run one case in its folder and write its row (``case.json``)."""
    case_dir = _case_dir(out_dir, index)
    case_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    row = _row_head(index, case, key)
    try:
        result = dict(run_case(case, case_dir))
        status = str(result.pop("status", COMPLETED))
        row.update(result)
        row.update(status=status, error=row.get("error", ""))
    except Exception as exc:  # noqa: BLE001 - a failing case is data, not a crash
        status = getattr(exc, "status", FAILED)
        row.update(status=status if status in STATUSES else FAILED,
                   error=f"{type(exc).__name__}: {exc}")
    row["wall_s"] = time.perf_counter() - t0
    _write_json(case_dir / "case.json", row)
    return row


def _failed_row(index: int, case: dict[str, Any], out: str, key: str, error: str,
                wall: float) -> dict[str, Any]:
    row = {**_row_head(index, case, key), "status": FAILED, "error": error, "wall_s": wall}
    _case_dir(out, index).mkdir(parents=True, exist_ok=True)
    _write_json(_case_dir(out, index) / "case.json", row)
    return row


def _die_with_parent() -> None:
    """Linux: ask for SIGKILL when the study process dies, so a killed study leaves no case
    running on (a rerun would run it a second time, concurrently)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _child(conn: Any, run_case: RunCase, index: int, case: dict[str, Any], out: str,
           key: str) -> None:
    _die_with_parent()
    try:  # a stop signal that came while the process started is taken here, in the case
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
        conn.send(_run_one(run_case, index, case, out, key))
    except KeyboardInterrupt:  # the study is stopping: the case's partial results are
        pass  # written, it has no row (it runs again on a rerun)
    except OSError as exc:  # a full disk ends the study (its line, exit 4), not the case
        if exc.errno not in NO_ROOM:
            raise
        conn.send(exc)
    finally:
        conn.close()


class _Cases:
    """The case processes running now, so that a stopping study ends them all at once."""

    GRACE = 5.0  # s a case has to write its partial results after SIGTERM

    def __init__(self) -> None:
        self.procs: set[Any] = set()
        self.lock = threading.Lock()
        self.stopping = threading.Event()

    def start(self, proc: Any) -> bool:
        """Start ``proc`` unless the study is stopping."""
        with self.lock:
            if self.stopping.is_set():
                return False
            # blocked across the fork: a SIGTERM to a child still starting waits for its
            # case (_child) instead of breaking multiprocessing's bootstrap
            before = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
            try:
                proc.start()
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, before)
            self.procs.add(proc)
            return True

    def done(self, proc: Any) -> None:
        with self.lock:
            self.procs.discard(proc)

    def stop(self) -> None:
        """SIGTERM to every running case (each writes what it computed), SIGKILL to those
        still running :attr:`GRACE` s later."""
        with self.lock:
            self.stopping.set()
            procs = list(self.procs)
        for p in procs:
            with contextlib.suppress(ProcessLookupError):
                os.kill(p.pid, signal.SIGTERM)
        end = time.monotonic() + self.GRACE
        for p in procs:
            p.join(max(0.0, end - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join()


def _death(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


def _timed_out(timeout: float | None) -> str:
    return f"case_timeout: the case ran longer than {timeout:g} s and was stopped"


def _run_limited(run_case: RunCase, index: int, case: dict[str, Any], out: str, key: str,
                 timeout: float) -> dict[str, Any]:
    """A Dask task: :func:`_run_one` in a child process, killed after ``timeout`` s."""
    from functools import partial

    from cosim.studies.child import CaseDied, CaseTimeout, run_in_child

    t0 = time.perf_counter()
    try:
        return run_in_child(partial(_run_one, run_case, index, case, out, key), timeout)
    except (CaseTimeout, CaseDied) as exc:
        error = _timed_out(timeout) if isinstance(exc, CaseTimeout) else str(exc)
        return _failed_row(index, case, out, key, error, time.perf_counter() - t0)


def _run_isolated(run_case: RunCase, index: int, case: dict[str, Any], out: str, key: str,
                  timeout: float | None, cases: _Cases, retries: int = 1,
                  ) -> dict[str, Any] | None:
    """One case in a forked process of its own; retried once if that process dies. None if
    the study stopped (``cases.stopping``) before the case finished."""
    ctx = mp.get_context("fork")
    t0 = time.perf_counter()
    deaths = []
    for _ in range(retries + 1):
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_child, args=(send, run_case, index, case, out, key),
                           name=f"cosim-case{index}")
        if not cases.start(proc):
            send.close()
            recv.close()
            return None
        send.close()
        try:
            if not recv.poll(timeout):
                proc.kill()
                proc.join()
                return _failed_row(index, case, out, key, _timed_out(timeout),
                                   time.perf_counter() - t0)
            try:
                row = recv.recv()
            except EOFError:
                row = None
            proc.join()
        finally:
            recv.close()
            cases.done(proc)
        if isinstance(row, OSError):  # the disk is full: no retry, no row
            raise row
        if row is not None:
            return row
        if cases.stopping.is_set():
            return None
        deaths.append(_death(proc.exitcode))
    return _failed_row(index, case, out, key, f"worker process died ({', '.join(deaths)}), "
                       f"{len(deaths)} attempts", time.perf_counter() - t0)


def finished_rows(out: Path, keys: list[str]) -> dict[int, dict[str, Any]]:
    """Rows of the cases already finished in ``out``: ``case<i>/case.json`` holding the
    same key as case ``i`` of this run and a result (any status but ``failed``: a failed
    case, e.g. a crash or a broken installation, runs again)."""
    done = {}
    for i, key in enumerate(keys):
        path = _case_dir(out, i) / "case.json"
        try:
            row = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if row.get("key") == key and row.get("status") in STATUSES and \
                row["status"] != FAILED:
            done[i] = row
    return done


def run_sweep(run_case: RunCase, sweep: Sweep, out_dir: str | Path, workers: int | None = None,
              executor: str = "process", dask_address: str | None = None,
              on_row: Callable[[dict[str, Any], int], None] | None = None,
              fingerprint: Fingerprint | None = None,
              case_timeout: float | None = None, resume: bool = True) -> SweepResult:
    """Run every case of ``sweep`` not finished before; ``executor`` is "process"
    (default: a process per case), "thread", "serial" or "dask" (``dask_address`` of a
    scheduler, or a local cluster when None). ``fingerprint(case)`` gives the digests of
    the model files a case reads (part of its key); ``case_timeout`` (s, process
    and dask executors) stops a case that runs longer; ``resume`` False runs the finished cases
    again. ``on_row(row, n_cases)`` (if given) sees each
    finished case's row, those finished before first."""
    if workers is not None and workers < 1:
        raise ModelError(f"sweep workers = {workers}: give at least 1 (--workers 2), or none "
                         "for one per core")
    if executor not in EXECUTORS:
        raise ModelError(f"sweep executor {executor!r} unknown ({', '.join(EXECUTORS)})")
    out = Path(out_dir).expanduser().resolve()  # absolute: a Dask worker has its own cwd
    if out.exists() and not out.is_dir():
        raise ModelError(f"sweep folder {out} is a file, not a folder; name a new one (--out)")
    out.mkdir(parents=True, exist_ok=True)
    cases = sweep.cases()
    keys = [case_key(c, fingerprint(c) if fingerprint else None) for c in cases]
    done = finished_rows(out, keys) if resume else {}
    rows: list[dict[str, Any]] = []
    table = out / "results.csv"
    columns = ["case", *sweep.fixed, *sweep.parameters]

    last = [-math.inf]
    told = [0]  # rows on_row has seen

    def tell() -> None:
        while on_row is not None and told[0] < len(rows):
            told[0] += 1
            on_row(rows[told[0] - 1], len(cases))

    def record(row: dict[str, Any]) -> None:
        rows.append(row)
        tell()
        if time.monotonic() - last[0] > TABLE_INTERVAL:  # each row is in its case.json
            _write_table(table, sorted(rows, key=lambda r: r["case"]), columns)
            last[0] = time.monotonic()

    for i in sorted(done):
        record(done[i])
    todo = [(i, cases[i], keys[i]) for i in range(len(cases)) if i not in done]
    try:
        if executor == "serial":
            for i, c, k in todo:
                record(_run_one(run_case, i, c, str(out), k))
        elif executor in ("process", "thread"):
            _run_pool(run_case, todo, str(out), workers, executor, case_timeout, record)
        else:
            for row in _run_dask(run_case, todo, str(out), workers, dask_address,
                                 case_timeout):
                record(row)
    finally:  # also when stopped (Ctrl-C, SIGTERM: a second signal is ignored here): every
        tell()  # recorded row reaches on_row (the stop may have come inside record) and
        rows.sort(key=lambda r: r["case"])  # the finished cases' table is written
        _write_table(table, rows, columns)
    return SweepResult(rows, table, resumed=len(done))


def _run_pool(run_case: RunCase, todo: list[tuple[int, dict[str, Any], str]], out: str,
              workers: int | None, executor: str, case_timeout: float | None,
              record: Callable[[dict[str, Any]], None]) -> None:
    """The cases ``todo`` on a pool of threads, each running one case in a process of its
    own ("process") or in the thread ("thread"). Interrupted (Ctrl-C, SIGTERM), the cases
    not started are dropped and the running processes stopped at once (the running
    threads of "thread" finish their cases), then the interruption is raised again."""
    cases = _Cases()
    pool = ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1)
    if executor == "process":
        warm_up(run_case, [c for _, c, _ in todo])  # forked cases start warm
        futs = [pool.submit(_run_isolated, run_case, i, c, out, k, case_timeout, cases)
                for i, c, k in todo]
    else:
        futs = [pool.submit(_run_one, run_case, i, c, out, k) for i, c, k in todo]
    seen = set()
    try:
        for f in as_completed(futs):
            seen.add(f)
            if f.result() is not None:
                record(f.result())
    except KeyboardInterrupt:
        cases.stop()
        pool.shutdown(wait=True, cancel_futures=True)
        for f in futs:  # cases that finished while the study stopped
            if f not in seen and not f.cancelled() and f.exception() is None and f.result():
                record(f.result())
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def check_dask(address: str, timeout: float = 5.0) -> None:
    """:class:`CosimError` naming ``address`` unless a Dask scheduler answers there within
    ``timeout`` (s)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise CosimError("--dask needs dask: pip install 'cosim[dask]'") from None
    import logging

    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.comm", "tornado")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.CRITICAL)
    try:
        with Client(address, timeout=timeout):
            pass
    except Exception as exc:  # noqa: BLE001 - any failure to connect is the same to a user
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise CosimError(f"--dask {address}: no Dask scheduler answers there ({reason[:120]}); "
                         "start one with 'dask scheduler' and give its tcp://host:port, or "
                         "give --dask without an address for a local cluster") from None
    finally:
        for lg, lv in zip(quiet, levels, strict=True):
            lg.setLevel(lv)


def _run_dask(run_case: RunCase, todo: list[tuple[int, dict[str, Any], str]], out: str,
              workers: int | None, address: str | None, timeout: float | None = None,
              ) -> Iterator[dict[str, Any]]:
    """Rows of the cases ``todo`` run on Dask (each in a child process stopped after
    ``timeout`` s, if given); a case whose worker died (Dask retries it on another, then
    gives KilledWorker) or that Dask could not run is recorded failed."""
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise CosimError("the dask executor needs dask: pip install 'cosim[dask]'") from None
    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    try:
        with Client(address or cluster) as client:
            t0 = time.perf_counter()
            task, extra = (_run_one, ()) if timeout is None else (_run_limited, (timeout,))
            futs = {client.submit(task, run_case, i, c, out, k, *extra, pure=False): (i, c, k)
                    for i, c, k in todo}
            for f in dask_completed(list(futs)):
                try:
                    yield f.result()
                except Exception as exc:  # noqa: BLE001 - the worker died or was lost
                    i, c, k = futs[f]
                    yield _failed_row(i, c, out, k, f"Dask could not run the case "
                                      f"({type(exc).__name__}: {exc})", time.perf_counter() - t0)
    finally:
        if cluster is not None:
            cluster.close()


def _write_table(path: Path, rows: list[dict[str, Any]], first: list[str]) -> None:
    cols = list(dict.fromkeys(first + [k for r in rows for k in r]))
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)
