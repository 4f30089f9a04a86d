"""Solver backends behind one interface: ``get_solver(name, **options)``.

Names: ``lfopc`` (Snyman's leap-frog dynamic trajectory method with the
penalty phases, appendix B) and ``ipopt`` (IPOPT through ``casadi.nlpsol``).
"""

from .base import SolveResult, Solver, available_solvers, get_solver, register
from . import ipopt, lfopc

__all__ = ["SolveResult", "Solver", "available_solvers", "get_solver", "register"]

#: The backends, imported for their registration (each registers its name on import).
_BACKENDS = (ipopt, lfopc)
