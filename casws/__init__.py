"""casws: workspaces of planar parallel manipulators by the optimization approach.

Data flow::

    models/*.yaml -> model (Manipulator: CasADi graphs) -> membership (exact), problems (NLPs)
      -> solvers (lfopc, ipopt) -> tracing (classify; loops by chord or ray; checks; components)
      -> result (Workspace, JSON) -> plot / export / gradient / sweep / report / optimize

The names below are imported lazily (PEP 562): importing the package must not
import ``casws.model`` (or any other module with a command line), otherwise
``python -m casws.model`` prints runpy's "found in sys.modules" RuntimeWarning
on stderr before its own output.
"""

from __future__ import annotations

import importlib

from .errors import ModelError

__version__ = "0.1.0"

_LAZY = {
    "Manipulator": ".model",
    "load_model": ".model",
    "Problem": ".nlp",
    "SolveResult": ".solvers",
    "get_solver": ".solvers",
    "trace_workspace": ".tracing",
    "Workspace": ".result",
    "volume": ".volume",
}

__all__ = ["ModelError", "Manipulator", "load_model", "Problem", "SolveResult", "get_solver",
           "trace_workspace", "Workspace", "volume", "__version__"]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
