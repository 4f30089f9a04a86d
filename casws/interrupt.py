"""Ctrl-C and SIGTERM for the command lines: stop at the next sub-problem, keep what was traced.

:class:`Interrupt` is a context manager that the long-running command lines
(``casws.trace``, ``casws.sweep``, ``casws.report``) enter around their work.
The first SIGINT (Ctrl-C) or SIGTERM sets its cancel flag: the traces stop at
their next sub-problem and return their partial results (``complete: false``,
``stats["stopped"] = "interrupted"``), which the command line writes before it
exits with 130 (SIGINT) or 143 (SIGTERM).  A second Ctrl-C exits at once
(status 130), writing nothing more.

The flag is anything with ``is_set()``, as ``trace_workspace(cancel=...)``
takes it.  :class:`FileFlag` is one that crosses processes (the worker
processes of a sweep or a report): it is set when its file exists.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["Interrupt", "FileFlag", "shared_flag", "ignore_interrupts"]

#: Exit status of a run stopped by each signal (128 + the signal number, as a shell reports it).
EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}


class FileFlag:
    """A cancel flag shared with other processes on this machine: set when ``path`` exists.

    Picklable (it is only its path); :meth:`is_set` looks at the file at most every
    ``every`` seconds, so a tracer may ask it at every sub-problem.
    """

    def __init__(self, path, every: float = 0.2):
        self.path, self.every = str(path), every
        self._next, self._set = 0.0, False

    def __getstate__(self):
        return {"path": self.path, "every": self.every}

    def __setstate__(self, state):
        self.__init__(state["path"], state["every"])

    def set(self) -> None:
        Path(self.path).touch()
        self._set = True

    def is_set(self) -> bool:
        if not self._set:
            now = time.monotonic()
            if now >= self._next:
                self._next = now + self.every
                self._set = os.path.exists(self.path)
        return self._set

    def clear(self) -> None:
        """Remove the file (when the run is over)."""
        try:
            os.unlink(self.path)
        except OSError:
            pass


class Interrupt:
    """Within ``with Interrupt(flag) as it:``, SIGINT and SIGTERM set ``flag`` (a
    :class:`threading.Event` by default, or a :class:`FileFlag`); a second SIGINT exits at once.

    Attributes
    ----------
    flag : object with ``set()`` and ``is_set()``
        Give it to the traces as ``cancel``.
    signal : int or None
        The first signal received.
    """

    def __init__(self, flag=None, quiet: bool = False):
        self.flag = threading.Event() if flag is None else flag
        self.signal, self.quiet, self._old = None, quiet, {}

    @property
    def status(self) -> int | None:
        """The exit status for the signal received (130 or 143), or None."""
        return None if self.signal is None else EXIT_STATUS[self.signal]

    def _handle(self, signum, frame):
        if self.signal is not None and signum == signal.SIGINT:
            # the second Ctrl-C: at once, nothing more written
            os.write(2, b"\ncasws: interrupted again: exiting now\n")
            os._exit(EXIT_STATUS[signal.SIGINT])
        if self.signal is None:
            self.signal = signum
            self.flag.set()
            if not self.quiet:
                name = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"
                print(f"\ncasws: {name}: stopping at the next sub-problem to write what was traced "
                      "(Ctrl-C again to exit at once)", file=sys.stderr, flush=True)

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in EXIT_STATUS:
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()
        return False


def ignore_interrupts() -> None:
    """In a worker process: leave Ctrl-C to the main process (the terminal sends it to every
    process in the foreground group), which stops the workers' traces through the cancel flag."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def shared_flag(cancel):
    """A :class:`FileFlag` that is set as soon as ``cancel`` is (anything with ``is_set()``),
    for worker processes; ``cancel`` itself when it is None or a FileFlag already."""
    if cancel is None or isinstance(cancel, FileFlag):
        yield cancel
        return
    fd, path = tempfile.mkstemp(prefix="casws-cancel-")
    os.close(fd)
    os.unlink(path)
    flag, over = FileFlag(path), threading.Event()

    def watch():
        while not over.wait(0.1):
            if cancel.is_set():
                flag.set()
                return
    threading.Thread(target=watch, daemon=True).start()
    try:
        yield flag
    finally:
        over.set()
        flag.clear()
