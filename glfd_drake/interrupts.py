"""Ctrl-C, SIGTERM and SIGHUP as one exception, so that every command can save what it has before it exits.

Python turns only SIGINT (Ctrl-C) into an exception; SIGTERM (`kill`, a batch system, a closing IDE) and
SIGHUP (a closed terminal or ssh session) kill the process where it stands, losing a recording or a map
build in progress. While `signals_raise_interrupted()` is active, all three raise `Interrupted` in the main
thread, which the commands catch like Ctrl-C: they save what they have, say what was kept, and exit with
128 + the signal number (130 for Ctrl-C), the shell's convention. `signals_deferred()` protects the saving
itself: a second signal while files are written waits until they are complete.

A signal that arrives while a module is being imported is held until the import has finished (looked at
again every 50 ms, on SIGALRM): an exception raised inside an extension module's initialisation (pydrake
calls back into Python while it starts) breaks the module for good and prints a traceback of its own.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["Interrupted", "signal_number_of", "signals_raise_interrupted", "signals_deferred"]

_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class Interrupted(KeyboardInterrupt):
    """A command stopped by a signal (a KeyboardInterrupt, so code that handles Ctrl-C handles all three)."""

    def __init__(self, signal_number: int = signal.SIGINT):
        self.signal_number = int(signal_number)
        super().__init__(self.signal_name)

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signal_number).name

    @property
    def exit_code(self) -> int:
        """128 + the signal number: 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP."""
        return 128 + self.signal_number


def signal_number_of(interruption: KeyboardInterrupt) -> int:
    """The signal behind a KeyboardInterrupt (a plain one is Ctrl-C)."""
    return getattr(interruption, "signal_number", int(signal.SIGINT))


_RETRY_SECONDS = 0.05
_pending: list[int] = []  # signals held while an import runs


def _inside_import(frame) -> bool:
    """Whether the interrupted frame runs (directly or through an extension's callback) inside an import."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _hold_for_later(signal_number: int) -> bool:
    """Holds a signal until the running import has finished; False where no timer can look again."""
    if not hasattr(signal, "setitimer"):
        return False
    _pending.append(signal_number)
    signal.setitimer(signal.ITIMER_REAL, _RETRY_SECONDS)
    return True


def _raise_interrupted(signal_number, frame):
    if _inside_import(frame) and _hold_for_later(signal_number):
        return
    _pending.clear()
    raise Interrupted(signal_number)


def _raise_pending(_signal_number, frame):
    """SIGALRM: raises the held signal once no import runs any more (else looks again later)."""
    if not _pending:
        return
    if _inside_import(frame):
        signal.setitimer(signal.ITIMER_REAL, _RETRY_SECONDS)
        return
    number = _pending[0]
    _pending.clear()
    raise Interrupted(number)


def _install(handler, retry=None) -> dict | None:
    """Installs `handler` for the three signals (and `retry` for SIGALRM); returns the previous handlers
    (None off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    numbers = _SIGNALS + ((signal.SIGALRM,) if retry is not None and hasattr(signal, "SIGALRM") else ())
    previous = {number: signal.getsignal(number) for number in numbers}
    for number in _SIGNALS:
        signal.signal(number, handler)
    if len(numbers) > len(_SIGNALS):
        signal.signal(signal.SIGALRM, retry)
    return previous


def _restore(previous: dict | None) -> None:
    if previous is not None:
        for number, handler in previous.items():
            signal.signal(number, handler if handler is not None else signal.SIG_DFL)


@contextlib.contextmanager
def signals_raise_interrupted():
    """While active, SIGINT, SIGTERM and SIGHUP raise `Interrupted` in the main thread (the previous
    handlers are restored afterwards; off the main thread nothing changes)."""
    previous = _install(_raise_interrupted, _raise_pending)
    try:
        yield
    finally:
        if previous is not None and hasattr(signal, "setitimer"):
            signal.setitimer(signal.ITIMER_REAL, 0)
        _pending.clear()
        _restore(previous)


@contextlib.contextmanager
def signals_deferred():
    """While active, the three signals are only remembered; the first one is raised as `Interrupted` when
    the block ends. For writing files that must be complete (a recording being saved after Ctrl-C)."""
    received = []
    previous = _install(lambda number, frame: received.append(number))
    try:
        yield
    finally:
        _restore(previous)
    if received:
        raise Interrupted(received[0])
