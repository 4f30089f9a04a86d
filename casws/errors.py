"""Errors and the one-line command-line error convention."""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ["ModelError", "cli_error", "one_line", "ArgumentParser", "one_line_warnings", "protect_negative_values"]


class ModelError(ValueError):
    """A malformed model: the message names the file and the key path.

    Example: ``models/x.yaml: legs[2].min: must be a positive number, got -1``.
    """

    def __init__(self, source, keypath: str, what: str):
        self.source = str(source)
        self.keypath = keypath
        self.what = what
        super().__init__(f"{self.source}: {keypath}: {what}")


#: Longest message printed by :func:`cli_error`; a longer one (a hostile file's value quoted in
#: it) keeps its start and end around a note of what was cut.
MAX_MESSAGE = 600


def one_line(message, limit: int = MAX_MESSAGE) -> str:
    """``message`` on one line, whitespace runs as one space, at most about ``limit`` characters."""
    text = " ".join(str(message).split())
    if len(text) > limit:
        cut = len(text) - limit
        text = f"{text[:limit - 100]} ... ({cut:,} characters cut) ... {text[-100:]}"
    return text


def cli_error(message) -> int:
    """Print ``casws: error: <message>`` on one line to stderr; return exit status 2."""
    print(f"casws: error: {one_line(message)}", file=sys.stderr)
    return 2


class ArgumentParser(argparse.ArgumentParser):
    """argparse with casws's one-line error convention (``casws: error: ...``, exit status 2).

    A command run as ``casws COMMAND`` (the console command) calls itself so in its usage,
    instead of ``python -m casws.COMMAND``.
    """

    def __init__(self, *args, prog=None, **kwargs):
        argv0 = sys.argv[0] if sys.argv else ""
        if prog and prog.startswith("python -m casws.") and (
                os.path.basename(argv0) == "casws" or argv0.endswith(os.path.join("casws", "__main__.py"))):
            prog = "casws " + prog[len("python -m casws."):]
        super().__init__(*args, prog=prog, **kwargs)

    def error(self, message):
        sys.exit(cli_error(f"{self.prog}: {message}"))


def protect_negative_values(argv, options) -> list:
    """Keep negative number expressions after the given options values, not options.

    argparse takes ``-30deg``, ``-pi/6`` or ``-sqrt(2)`` for an option (only plain negative
    numbers pass); a leading space keeps such an expression a value (parse_number ignores it).

    Parameters
    ----------
    argv : sequence of str
    options : dict
        Option -> number of values it takes (``{"--phi": 1, "--phi-range": 2}``).
    """
    from .expr import ExprError, parse_number
    argv = list(argv)
    for i, arg in enumerate(argv):
        for j in range(i + 1, min(i + 1 + options.get(arg, 0), len(argv))):
            if argv[j].startswith("-"):
                try:
                    parse_number(argv[j])
                except ExprError:
                    continue
                argv[j] = " " + argv[j]
    return argv


class one_line_warnings:
    """Context manager for command lines: warnings shown as one line each,
    ``casws: warning: <message>`` on stderr; the global state is restored on exit."""

    def __enter__(self):
        import warnings
        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()

        def show(message, category, filename, lineno, file=None, line=None):
            print(f"casws: warning: {' '.join(str(message).split())}", file=sys.stderr)

        warnings.showwarning = show
        return self

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)
