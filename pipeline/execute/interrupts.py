"""Ctrl-C during `pipeline run`: the study stops between batches, never inside the kernel's calls.

Python raises KeyboardInterrupt at whatever bytecode the main thread runs next.
While a batch flies in that thread (``--jobs 1``) that can be one of numba's
callbacks into Python (the dispatcher's type checks, its cache's unpickler),
where it surfaces as a ``SystemError`` that the worker takes for a failing
flight, and the study went on. So while runs fly (``flying``) SIGINT only
sets a flag: the runner dispatches no more batches, writes those that finish
and raises KeyboardInterrupt from its own code. At any other moment SIGINT
raises at once, as Python's own handler does. Either way ``requested`` says
that one came, for an exception a library made of it (OpenTURNS turns a
KeyboardInterrupt raised in its callback into a RuntimeError).
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from types import FrameType
from typing import Callable, Iterator

_requested = threading.Event()  # a SIGINT came since the command (or the current flight) began
_flying = threading.Event()  # runs are flying: a SIGINT only sets _requested


def on_sigint(signum: int, frame: FrameType | None) -> None:
    """The SIGINT handler: note the interrupt; raise it unless runs are flying."""
    _requested.set()
    if not _flying.is_set():
        raise KeyboardInterrupt


@contextmanager
def handled() -> Iterator[None]:
    """Handle SIGINT with ``on_sigint`` for a command (in the main thread), so that ``requested``
    knows of an interrupt whatever became of its KeyboardInterrupt."""
    _requested.clear()
    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, restorable(previous))


def restorable(handler: Callable | int | None) -> Callable | int:
    """A handler ``signal.getsignal`` returned, as ``signal.signal`` takes it back (None: one
    set from C, replaced by Python's own)."""
    return signal.default_int_handler if handler is None else handler


def requested() -> bool:
    """True once a SIGINT has come during this command."""
    return _requested.is_set()


@contextmanager
def flying() -> Iterator[Callable[[], bool]]:
    """While runs fly: a SIGINT only sets the flag this yields a test of; on leaving, a
    KeyboardInterrupt if one came. Outside the main thread (which alone gets signals) it only
    yields the test."""
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if main else None
    _requested.clear()
    _flying.set()
    try:
        yield _requested.is_set
    finally:
        _flying.clear()
        if main:
            signal.signal(signal.SIGINT, restorable(previous))
    if _requested.is_set():
        raise KeyboardInterrupt
