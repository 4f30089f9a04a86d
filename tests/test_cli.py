"""The console command ``casws``: the same code as the ``python -m casws.<command>`` forms."""

from __future__ import annotations

import importlib.machinery
import json
import subprocess
import sys
import types
from pathlib import Path

import pytest

import casws
from casws import cli

from conftest import MODELS

ALL = ("trace", "model", "sweep", "report", "crosscheck", "grid", "export")


def _casws():
    """The installed console script (next to this interpreter), else ``python -m casws``."""
    script = Path(sys.executable).with_name("casws")
    return [str(script)] if script.exists() else [sys.executable, "-m", "casws"]


def test_help_lists_every_command(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in ALL:
        assert f"\n  {name} " in out
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out == f"casws {casws.__version__}\n"


def test_no_or_unknown_command_is_one_line_exit_2(capsys):
    assert cli.main([]) == 2
    assert "usage: casws COMMAND" in capsys.readouterr().err
    assert cli.main(["trase"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("casws: error: casws: unknown command 'trase'")


def test_each_command_is_its_module_main(capsys):
    """``casws COMMAND --help`` is the module's own parser (each exits 0 from argparse)."""
    for name in ALL:
        with pytest.raises(SystemExit) as exc:
            cli.main([name, "--help"])
        assert exc.value.code == 0
        assert "usage:" in capsys.readouterr().out


def test_optimize_is_picked_up_when_present(monkeypatch, capsys):
    """A casws.optimize module (another issue's) becomes ``casws optimize`` without a change here."""
    if importlib.util.find_spec("casws.optimize") is None:
        assert "optimize" not in cli.commands()
    mod = types.ModuleType("casws.optimize")
    mod.__spec__ = importlib.machinery.ModuleSpec("casws.optimize", None)
    mod.main = lambda argv: 7 if argv == ["x"] else 1
    monkeypatch.setitem(sys.modules, "casws.optimize", mod)
    assert "optimize" in cli.commands()
    assert cli.main(["optimize", "x"]) == 7
    cli.main(["--help"])
    assert "\n  optimize " in capsys.readouterr().out


def test_console_script_traces_as_python_m(tmp_path):
    """``casws trace`` and ``python -m casws.trace``: the same result (all but the seconds)."""
    docs, procs = [], []
    for k, cmd in enumerate((_casws() + ["trace"], [sys.executable, "-m", "casws.trace"])):   # both at once
        procs.append(subprocess.Popen(cmd + [str(MODELS / "two_leg_L3.yaml"), "--solver", "ipopt", "--quiet",
                                             "--out", str(tmp_path / f"w{k}.json"), "--plot",
                                             str(tmp_path / f"w{k}.png")],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path))
    for k, p in enumerate(procs):
        try:
            _, err = p.communicate(timeout=300)
        finally:
            if p.poll() is None:
                p.kill()
        assert p.returncode == 0, err
        doc = json.loads((tmp_path / f"w{k}.json").read_text())
        doc["stats"].pop("seconds")
        docs.append(doc)
    assert docs[0] == docs[1]
    assert docs[0]["complete"] and docs[0]["area"] > 0
    # a usage line names the command as it was typed
    res = subprocess.run(_casws() + ["model", "--help"], capture_output=True, text=True, timeout=120)
    assert res.stdout.startswith("usage: casws model "), res.stdout


def test_exit_now_runs_exit_handlers_and_flushes(tmp_path):
    """cli.exit_now: the status, what was printed but not yet flushed (stdout to a pipe is
    block-buffered), and the exit handlers' work all survive the exit without teardown."""
    flag = tmp_path / "atexit.txt"
    code = ("import atexit, sys; from casws.cli import exit_now; "
            f"atexit.register(lambda: open({str(flag)!r}, 'w').write('ran')); "
            "print('buffered line'); sys.stderr.write('err line'); exit_now(3)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 3 and p.stdout == "buffered line\n" and p.stderr == "err line"
    assert flag.read_text() == "ran"


def test_a_reader_that_goes_away_is_exit_141_not_a_traceback(tmp_path):
    """``python -m casws.trace ... | head -0``: stdout's reader gone before the run prints; the
    run still writes its result and figure, then ends with 141 (128 + SIGPIPE) at its first
    print, with no traceback."""
    out, png = tmp_path / "ws.json", tmp_path / "ws.png"
    p = subprocess.Popen([sys.executable, "-m", "casws.trace", str(MODELS / "two_leg_L1.yaml"), "--out", str(out),
                          "--plot", str(png)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()                                   # the reader is gone
    err = p.stderr.read()
    assert p.wait(timeout=120) == 141, err
    assert "Traceback" not in err and out.exists() and png.exists()
