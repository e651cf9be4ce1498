"""Ctrl-C and SIGTERM: a run stops between steps, on every rank together, with its outputs.

:func:`catching` (the command line wraps a run in it) installs handlers for SIGINT and SIGTERM:

- in serial the handler raises at once (:class:`KeyboardInterrupt`, or :class:`Terminated`
  for SIGTERM) outside the sections below (e.g. while meshing), as Python's own Ctrl-C does;
- under MPI it only records the signal: a rank raising in the middle of a collective call
  would leave the others waiting for it for ever (``mpiexec`` forwards a SIGTERM or Ctrl-C it
  receives to every rank, but not at the same instant). :func:`poll`, called by the pipeline
  where every rank is (after the set-up, before every step), reduces the flag over the ranks
  and raises the same exception on all of them.

While the final outputs are written (:func:`shielded`) the handlers only record: what was
computed is written in full, and the signal is then dropped (the run ends as it would have).
Between the first output and the first step, and during every step (:func:`held`), they
record too, and the next :func:`poll` (before the next step) stops the run with its outputs:
a step is never cut in the middle, so the state, the step count and every table written
agree (in serial the handler would otherwise raise between a step and its energy row).
Without :func:`catching` (library use) :func:`shielded` still holds Ctrl-C back there.

gmsh's ``initialize`` resets the process's signal handlers to the defaults (SIGTERM would then
kill the run without outputs, a closed pipe would kill it silently): :func:`keep_handlers`
puts Python's back (:mod:`fenics_rockfrac.meshes` wraps gmsh in it).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from mpi4py import MPI

__all__ = ["Terminated", "catching", "held", "keep_handlers", "poll", "shielded"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the run ends with status ``interrupted``."""

    signal_name = "SIGTERM"


class _State:
    active = False  # catching() is in force
    collective = False  # record only, raise in poll() (under MPI)
    shield = 0  # depth of shielded() sections
    pending = 0  # the first signal received and not acted on (0: none)


_S = _State()


def _exception(signum: int) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _handler(signum: int, frame: Any) -> None:
    if not _S.pending:
        _S.pending = signum
    if _S.shield or _S.collective:
        return
    _S.pending = 0
    raise _exception(signum)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def catching(comm: MPI.Comm = MPI.COMM_WORLD) -> Iterator[None]:
    """SIGINT and SIGTERM stop the run as the module says; the old handlers are put back after.

    Args:
        comm: The run's communicator (more than one rank: the signal is acted on in
            :func:`poll`).
    """
    if not _main_thread():  # signal handlers can only be set from the main thread
        yield
        return
    old = {s: signal.getsignal(s) for s in SIGNALS}
    _S.active, _S.collective, _S.shield, _S.pending = True, comm.size > 1, 0, 0
    for s in SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s in SIGNALS:
            signal.signal(s, old[s] if old[s] is not None else signal.SIG_DFL)
        _S.active, _S.collective, _S.shield, _S.pending = False, False, 0, 0


def poll(comm: MPI.Comm) -> None:
    """Raise the stop of a signal received on any rank (collective under :func:`catching`)."""
    if not _S.active or _S.shield:
        return
    signum = _S.pending
    if _S.collective:
        signum = int(comm.allreduce(signum, op=MPI.MAX))
    if signum:
        _S.pending = 0
        raise _exception(signum)


@contextmanager
def shielded() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the body runs (the final outputs); then drop them."""
    own = not _S.active and _main_thread() and \
        signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if own:
        signal.signal(signal.SIGINT, _handler)
    _S.shield += 1
    try:
        yield
    finally:
        _S.shield -= 1
        if not _S.shield:
            _S.pending = 0
        if own:
            signal.signal(signal.SIGINT, signal.default_int_handler)


@contextmanager
def held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the body runs; the next :func:`poll` acts on them.

    For the stretch between the first output and the step loop, where the run could not yet
    write what it computed.
    """
    _S.shield += 1
    try:
        yield
    finally:
        _S.shield -= 1


@contextmanager
def keep_handlers() -> Iterator[Callable[[], None]]:
    """Keep Python's signal handlers through a library that resets them (gmsh).

    Yields a function that puts them back; it is called again on exit.
    """
    if not _main_thread():
        yield lambda: None
        return
    saved = {}
    for s in signal.valid_signals():
        try:
            h = signal.getsignal(s)
        except (OSError, ValueError):
            continue
        if callable(h) or h is signal.SIG_IGN:  # Python's own (SIG_DFL needs no repair)
            saved[s] = h

    def restore() -> None:
        for s, h in saved.items():
            try:
                signal.signal(s, h)
            except (OSError, ValueError):
                pass

    try:
        yield restore
    finally:
        restore()
