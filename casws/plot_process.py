"""The figure of a result, drawn by a second process that gets ready while the run traces.

Importing matplotlib and drawing a workspace take about a second of a
``python -m casws.trace`` run, as much as tracing a small design.  So the
command starts ``python -m casws.plot_process`` before it traces: that
interpreter imports matplotlib on the other core meanwhile, draws a throwaway
figure (the first figure of a process loads its fonts) and makes the empty
figure of the request (:func:`casws.result.plot_figure`, with its ticks) unless
a request is already there, then waits for one request on stdin: a JSON line ``{"png":
PATH, "bytes": N}`` and the N bytes of the pickled
:class:`~casws.result.Workspace` (the run's own object, sent by the parent
that started this process: nothing else writes to this pipe).  It saves the
figure (:meth:`~casws.result.Workspace.save_plot`) and answers ``ok`` (or
``error: <why>``) on stdout.  The run sends the request before it writes its
JSON, which it does while the figure is drawn.  :class:`PlotProcess` is the
run's side; when the process cannot be started or fails, the run draws the
figure itself, so that the figure never depends on it.  The process exits
after its one request, or as soon as its stdin is closed (the run ended or
was stopped).
"""

from __future__ import annotations

import json
import os
import pickle
import select
import subprocess
import sys
import warnings
from pathlib import Path

__all__ = ["PlotProcess"]


class PlotProcess:
    """The run's side of the plotting process (module docstring).

    Parameters
    ----------
    timeout : float
        Longest wait for the figure, in seconds, before the run draws it itself.
    """

    def __init__(self, timeout: float = 60.0):
        self.timeout = timeout
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)      # this casws, even if not installed
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ResourceWarning)
                self.proc = subprocess.Popen([sys.executable, "-m", "casws.plot_process"], stdin=subprocess.PIPE,
                                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
        except OSError:
            self.proc = None
        self.sent = False

    def request(self, ws, png_path) -> bool:
        """Send the figure of the :class:`~casws.result.Workspace` ``ws``, to be saved to
        ``png_path``; True when it was sent (then :meth:`wait` for it)."""
        if self.proc is None:
            return False
        try:
            data = pickle.dumps(ws, protocol=pickle.HIGHEST_PROTOCOL)
            head = json.dumps({"png": str(png_path), "bytes": len(data)}).encode() + b"\n"
            self.proc.stdin.write(head + data)
            self.proc.stdin.close()
        except (OSError, ValueError, pickle.PicklingError):
            self.close()
            return False
        self.sent = True
        return True

    def wait(self) -> bool:
        """True when the process saved the figure :meth:`request` sent."""
        if self.proc is None or not self.sent:
            return False
        try:
            ready = select.select([self.proc.stdout], [], [], self.timeout)[0]
            answer = self.proc.stdout.readline().strip() if ready else b""
            self.proc.wait(timeout=5)
        except (OSError, ValueError, subprocess.TimeoutExpired):
            answer = b""
        self.close()
        return answer == b"ok"

    def save(self, ws, png_path) -> bool:
        """:meth:`request` and :meth:`wait`: True when the process saved the figure."""
        return self.request(ws, png_path) and self.wait()

    def close(self) -> None:
        """End the process (a run that draws nothing, or one that gave up waiting)."""
        if self.proc is None:
            return
        try:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait(timeout=5)
            for f in (self.proc.stdin, self.proc.stdout):
                f.close()
        except (OSError, ValueError, subprocess.TimeoutExpired):
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _serve() -> int:
    """The plotting process: matplotlib first, then one request (module docstring)."""
    import importlib
    for name in ("matplotlib.figure", "matplotlib.backends.backend_agg"):    # the slow imports, first
        importlib.import_module(name)
    from .result import Workspace, plot_figure
    figure = None
    if not select.select([sys.stdin], [], [], 0)[0]:
        _warm_up()                                 # while the run still traces
        figure = plot_figure(ticks=12)
    line = sys.stdin.buffer.readline()
    if not line.strip():
        return 0                                   # the run closed the pipe: nothing to draw
    try:
        req = json.loads(line)
        ws = pickle.loads(sys.stdin.buffer.read(int(req["bytes"])))
        if not isinstance(ws, Workspace):
            raise TypeError(f"not a Workspace: {type(ws).__name__}")
        ws.save_plot(req["png"], figure=figure)
    except Exception as exc:  # noqa: BLE001 - the run draws the figure itself
        print(f"error: {type(exc).__name__}: {exc}", flush=True)
        return 1
    print("ok", flush=True)
    return 0


def _warm_up() -> None:
    """Draw a small throwaway figure: the first figure of a process loads fonts and fills caches
    (a third of the time to draw a workspace), so that the run's figure does not wait for that."""
    import io

    from matplotlib.figure import Figure
    fig = Figure(figsize=(2, 2))
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0], ".-")
    ax.annotate("x", (0.5, 0.5), textcoords="offset points", xytext=(3, 3), fontsize=7)
    ax.set_title("x", fontsize=9)
    fig.savefig(io.BytesIO(), format="png", dpi=50)


if __name__ == "__main__":
    status = _serve()
    sys.stdout.flush()
    # no interpreter teardown (a sixth of a second with matplotlib loaded): the run waits for
    # this process to end, and everything it wrote is closed
    os._exit(status)
