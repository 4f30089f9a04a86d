"""``casws COMMAND ...``: the console command, one entry for every command line of casws.

``casws trace ...`` runs the same code as ``python -m casws.trace ...`` (each
command's ``main(argv)``), and so on for every command below; ``casws
optimize`` is there when casws has its optimize module.  ``casws --help``
lists the commands, ``casws --version`` prints the version.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys

from . import __version__
from .errors import cli_error

__all__ = ["COMMANDS", "commands", "main", "run", "exit_now"]

#: command -> (module, what it does); a command whose module is not there is left out.
COMMANDS = {
    "trace": ("casws.trace", "trace the complete workspace of a model (JSON result, figure, exports)"),
    "model": ("casws.model", "summary of a model, or legs, margins and det A at a pose"),
    "sweep": ("casws.sweep", "trace every combination of varied model parameters, in parallel"),
    "report": ("casws.report", "every model, method and solver against the grid reference"),
    "crosscheck": ("casws.crosscheck", "every sub-problem of a trace through both solvers"),
    "grid": ("casws.grid", "the discretization method with exact membership (the reference)"),
    "export": ("casws.export", "a result file to CSV, GeoJSON, SVG, PDF or DXF"),
    "volume": ("casws.volume", "the volume of a spatial platform's constant-orientation workspace, by slices"),
    "optimize": ("casws.optimize", "optimize a design"),
}


def commands() -> dict:
    """The commands whose module this casws has (``optimize`` only when casws/optimize exists)."""
    return {name: spec for name, spec in COMMANDS.items() if importlib.util.find_spec(spec[0]) is not None}


def _help(cmds) -> str:
    width = max(map(len, cmds))
    lines = ["usage: casws COMMAND [ARGS ...]", "       casws COMMAND --help | casws --version", "",
             "Workspaces of planar parallel manipulators (the optimization approach: ray and chord methods).", "",
             "commands (each the same as python -m casws.COMMAND):"]
    lines += [f"  {name:<{width}}  {what}" for name, (_, what) in cmds.items()]
    return "\n".join(lines)


def _entry(module: str):
    """The ``main`` of a command's module, or of its ``cli`` module for a package (casws.optimize)."""
    mod = importlib.import_module(module)
    main = getattr(mod, "main", None)
    return main if callable(main) else importlib.import_module(f"{module}.cli").main


def run(command_main, argv=None) -> int:
    """``command_main(argv)``, its exit status; a reader of stdout that went away (``casws ... |
    head``) ends it quietly with 141 (128 + SIGPIPE, as a shell reports it)."""
    try:
        return command_main(argv)
    except BrokenPipeError:               # the reader is gone: nothing to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


def exit_now(status: int) -> None:
    """End a command-line process with ``status`` without the interpreter's teardown (freeing
    casadi's and numpy's objects and modules, about 0.06 s of a trace): the exit handlers run,
    the standard streams are flushed, and what the run wrote is closed already."""
    import atexit
    getattr(atexit, "_run_exitfuncs", lambda: None)()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status if isinstance(status, int) else 1)


def main(argv=None) -> int:
    """Dispatch ``argv`` (default ``sys.argv[1:]``) to a command's ``main``; returns its exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cmds = commands()
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_help(cmds), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    if argv[0] in ("-V", "--version"):
        print(f"casws {__version__}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in cmds:
        return cli_error(f"casws: unknown command {name!r} (commands: {', '.join(cmds)}; casws --help)")
    return run(_entry(cmds[name][0]), rest)


if __name__ == "__main__":
    sys.exit(main())
