"""The run status vocabulary, one for run.json, report.md, sweep rows and the exit code.

=========================== ==== =============================================================
status                      exit meaning
=========================== ==== =============================================================
completed                   0    the run reached its end (the mission: every phase done) and
                                 every check passed
completed-with-violations   1    as completed, but named limits were exceeded (joint rates,
                                 capture error outside tolerance)
(bad input)                 2    a missing or invalid file, option or parameter; nothing ran
unstable                    3    a watchdog check tripped (coupling energy, pressure bounds,
                                 oscillation at the macro-step frequency) or the solution
                                 diverged (non-finite values, Newton failure); with
                                 ``on_unstable = "warn"`` the run went on, its results are
                                 still not to be trusted; a mission is so only if it is on
                                 the finest rung of its step ladder
                                 (:mod:`cosim.master.refinement`)
failed                      4    a component failed (an FMU error, a discarded step)
incomplete                  5    the stop time came before the mission ended
interrupted                 130  stopped by Ctrl-C (130), SIGTERM (143) or SIGHUP (129): the
                                 exit code is 128 + the signal; what it computed is written
                                 (run.json, signals.csv); never a sweep case's status (an
                                 interrupted sweep resumes its unfinished cases)
running                     -    run.json of a run going on, or of one whose process died
                                 (a crash, SIGKILL): signals.csv holds its rows up to then
=========================== ==== =============================================================

A sweep exits with the code of its worst case (failed > unstable > incomplete >
completed-with-violations > completed).
"""

from __future__ import annotations

import re

COMPLETED = "completed"
VIOLATIONS = "completed-with-violations"
INCOMPLETE = "incomplete"
UNSTABLE = "unstable"
FAILED = "failed"
INTERRUPTED = "interrupted"
RUNNING = "running"

STATUSES = (COMPLETED, VIOLATIONS, INCOMPLETE, UNSTABLE, FAILED)  # worst last
EXIT_CODES = {COMPLETED: 0, VIOLATIONS: 1, UNSTABLE: 3, FAILED: 4, INCOMPLETE: 5,
              INTERRUPTED: 130}
BAD_INPUT_EXIT = 2

#: failure messages that show divergence rather than a broken component
_DIVERGENCE = re.compile(r"diverged|Exudyn step .* failed|Exudyn failed|Newton|"
                         r"did not converge", re.IGNORECASE)
_NON_FINITE = re.compile(r"not finite|non-finite", re.IGNORECASE)


def failure_status(message: str, coupled: list[str] | None = None) -> str:
    """``unstable`` for a failure message that shows divergence: a diverged model, an
    Exudyn / Newton failure, an algebraic loop that did not converge, or a non-finite
    output or state of a component in ``coupled`` (the power-bonded ones; None: any);
    else ``failed`` (a broken component, or a source that produced a non-finite value)."""
    if _DIVERGENCE.search(message):
        return UNSTABLE
    if _NON_FINITE.search(message):
        if coupled is None:
            return UNSTABLE
        names = "|".join(re.escape(n) for n in coupled)
        if names and re.match(rf"(?:{names})[.:]", message):
            return UNSTABLE
    return FAILED


def worst(statuses: list[str] | tuple[str, ...]) -> str:
    """The most severe of ``statuses`` (``completed`` for none); unknown ones count as
    failed."""
    rank = {s: i for i, s in enumerate(STATUSES)}
    return max(statuses, key=lambda s: rank.get(s, len(STATUSES)), default=COMPLETED)


def exit_code(status: str) -> int:
    """The command line's exit code of ``status`` (unknown: as failed)."""
    return EXIT_CODES.get(status, EXIT_CODES[FAILED])
