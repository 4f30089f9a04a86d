"""casws.plot_process: the figure drawn by the second process is the run's own figure, and the
run draws it itself when that process fails."""

from __future__ import annotations

import numpy as np

from casws import trace as trace_cli
from casws.plot_process import PlotProcess

from conftest import MODELS


def _pixels(path):
    import matplotlib.image
    return np.asarray(matplotlib.image.imread(str(path)))


def test_plot_process_draws_the_runs_figure(tmp_path):
    """A traced two-leg result: the PNG of the plotting process (from the pickled result) has the
    pixels of the PNG drawn in the run from the result in memory, and of the one drawn from the
    written JSON read back; and so has the command's."""
    from casws.model import load_model
    from casws.result import Workspace
    from casws.tracing import trace_workspace
    ws = trace_workspace(load_model(MODELS / "two_leg_L3.yaml"), solver="ipopt")
    out = tmp_path / "r.json"
    ws.to_json(out)
    ws.save_plot(tmp_path / "here.png")
    Workspace.from_json(out).save_plot(tmp_path / "back.png")
    with PlotProcess() as pp:
        assert pp.save(ws, tmp_path / "there.png")
    a, b = _pixels(tmp_path / "here.png"), _pixels(tmp_path / "there.png")
    assert a.shape == b.shape and np.array_equal(a, b)
    assert np.array_equal(_pixels(tmp_path / "back.png"), a)
    assert trace_cli.main([str(MODELS / "two_leg_L3.yaml"), "--solver", "ipopt", "--out", str(tmp_path / "c.json"),
                           "--plot", str(tmp_path / "cli.png"), "--quiet"]) == 0
    assert np.array_equal(_pixels(tmp_path / "cli.png"), a)


def test_plot_process_failure_is_false_and_leaves_nothing(tmp_path):
    """A figure it cannot save (its folder is missing), or an object that is not a result:
    save() says False (the run then draws the figure itself), and the process has ended."""
    from casws.result import Workspace
    ws = Workspace(model="m", method="chord", solver="lfopc", loops=[])
    for what, png in ((ws, tmp_path / "missing" / "x.png"), ({"model": "m"}, tmp_path / "y.png")):
        pp = PlotProcess()
        assert pp.save(what, png) is False
        assert not png.exists()
        assert pp.proc.poll() is not None
    # closing a process that never got a request ends it too
    pp2 = PlotProcess()
    pp2.close()
    assert pp2.proc.poll() is not None


def test_tracing_imports_no_matplotlib():
    """The trace command and the tracer leave matplotlib to the plotting process (its import is
    most of what that process saves the run)."""
    import subprocess
    import sys
    code = ("import sys, casws.trace, casws.tracing, casws.solvers.lfopc, casws.solvers.ipopt, casws.model\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
