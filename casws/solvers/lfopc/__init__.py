"""LFOPC: Snyman's leap-frog dynamic trajectory method with penalty phases.

The method is that of thesis appendix B (Snyman's LFOP, (B.1)-(B.5), and its
constrained form LFOPC, (B.6)-(B.7)); the detailed step rules (step-size
limit, magnification, halving after gradient reversals, termination) follow
Snyman's published LFOP algorithm (Snyman, "The LFOPC leap-frog algorithm for
constrained optimization", Comp. Math. Appl. 40, 2000), whose numbered steps
are cited as [S3]...[S12].  One reading had to be chosen: after a speed drop
[S12] the next midpoint is taken towards the point the rejected step started
from (the code-level reading of "x^{k+2} = (x^{k+1} + x^k)/2" with x^k the
last accepted point), so that repeated drops halve back towards it.

Modules, one role each
----------------------
================  ==========================================================
``options``       :class:`LfopcOptions` (validated, frozen) and the default DELTA
``step``          one LFOP iteration (B.1)-(B.5), for CasADi SX and for numpy
``phases``        the phases of LFOPC (B.6)-(B.7) as a state machine around the
                  step; running them; reading the state they end in
``kernel``        per problem: the penalty, the step, its folds and the
                  compiled polish as CasADi functions; the recipe of its library
``library``       the kernel's compiled library in :mod:`casws.compiled`'s
                  cache: ``-O0`` first, then ``-O1``
``polish``        the check of the compiled polish, and the Python Newton/KKT
                  polish with its active-set corrections
``solver``        :class:`LfopcSolver`, registered as ``"lfopc"``
================  ==========================================================

How it is run
-------------
One leap-frog iteration (one gradient evaluation of the penalty function) is
written once, in :func:`.step.lfop_step`, against a tiny table of operations;
:func:`.phases.lfopc_step` wraps it in the phase machine of LFOPC (phase,
active set and objective scale live in the state, so one function runs
phases 0, 1 and 2 without returning to Python).  It is instantiated twice:

* symbolically in CasADi SX (``if_else`` for every branch of the interfering
  strategy, a ``done`` flag), wrapped in an MX short-circuit ``if_else`` on
  ``done`` (finished steps only copy the state), unrolled in blocks of 16 and
  iterated by ``Function.fold`` over chunks of 32 ... 2048 steps (the chunk
  is chosen from the previous solve's iteration count and re-called until
  ``done``), followed in the same call by two Gauss-Newton steps of the
  polish (:mod:`.kernel`).  These functions are C-generated, compiled with
  the machine's C compiler and kept in :mod:`casws.compiled`'s cache (in
  memory and on disk, ``$CASWS_CACHE`` or ``~/.cache/casws``), under a key
  that covers the problem's f and G, the kernel's layout and the source of
  every module that generates the functions (:mod:`.kernel`, :mod:`.phases`,
  :mod:`.step`, :mod:`casws.compiled`, :mod:`casws.nlp`, ...): regime
  ``"compiled"`` (~0.4 us per iteration for a 3-variable, 20-row problem,
  whose step has ~1300 operations; one solve is one call).  A cached library
  is loaded at once.  Otherwise the compiler runs in the background, started
  once a problem has been solved ``COMPILE_AFTER`` (16) times (structures
  solved only a few times are never compiled); until it is done (about a
  second per problem structure, once per machine) the same functions run in
  CasADi's virtual machine, regime ``"casadi"`` (~7 us per iteration).  The
  build is queued to the run's build process (:func:`casws.compiled.build`:
  a fresh interpreter at idle priority, which rebuilds the kernel's
  functions from the serialized problem, :meth:`.kernel.Kernel.recipe`,
  generates the C code, runs the compiler and moves the library into the
  cache).  It is held back for the first seconds of the run
  (:mod:`casws.compiled`), so that a short run does not share the machine
  with it; a run which ends first leaves it to the build process for the
  next run, at ``-O1``.  In a longer run the first build is at ``-O0`` (~3x
  faster to compile, so that it lands soon; the tracer announces its
  problems with :meth:`LfopcSolver.prepare` before its sample search); once
  it is loaded, an ``-O1`` build follows for later runs (:mod:`.library`).
  The SX step is built once per layout (n, npar, mg) around a symbolic call
  of the penalty (:func:`.phases.step_parts`); the compiled code also gets
  common subexpression elimination (``ca.cse``, the same values).
* in numpy, one Python call per step: regime ``"python"``, the readable
  reference (tests check that all three follow the identical trajectory).

``SolveResult.info["regime"]`` says which one ran.

Scale and defaults
------------------
Snyman's defaults are for problems of unit scale: time step dt0 = 0.5,
maximum step DELTA = 1, m = 3, delta1 = 0.001, gradient tolerance 1e-5.
casws's NLP variables are already scaled to order one by the problem
builders (lengths divided by the length scale L of section 4.2.8, phi by
the orientation scale W of :func:`casws.problems.orientation_scale`), so
these defaults carry over *in NLP units*:

* ``delta`` (DELTA): ``problem.meta["lfopc_delta"]`` if set; for problem (b)
  the chord length l / L (the radius of its circle: one step cannot carry the
  point around the circle past omega = 0, 4.2.8); for the ray problem (i)/(a)
  0.1 (``RAY_DELTA``: with the objective scale below, phase 0 then accepts
  violations of at most 5e-4, so that a ray started at the radiating point
  stops at its first exit from the workspace, as IPOPT started there does,
  instead of crossing a shallow infeasible gap to a farther local maximum of
  the reach); else 1 (one unit = L in length, W rad in phi).  A tracer may
  pass its own (per solver or per call, ``solve(..., delta=...)``) to keep
  the trace in the local valley of the boundary (B.5).
* objective scale: f enters the penalty as ``f_scale * f`` with f_scale =
  1 / max(1, |grad f(x0)| / DELTA), probed by one gradient evaluation before
  phase 0 ("phase -1").  Phase 0 then accepts violations of at most about
  |grad f| / (2 mu0) <= DELTA / 200: without it the angle omega of problem
  (b) (gradient 1/radius) outweighs the penalty of mu0 = 1e2, and the point
  travels around the circle past 0 and back to 2 pi without end, exactly the
  cycling 4.2.8 describes.  The minimiser does not depend on the scale.
* row weights (the beta_j of B.6): beta_j = 1 / |grad G_j(x0)|^2 for the
  rows whose gradient at x0 is longer than 1, else 1 (``phases.row_weights``).
  The units of the rows differ (a leg length over L, an angle in radians),
  and the gradient of a joint angle is 1 / (leg length / L): a short leg's
  angle limit had gradients of 18 against 1 for the lengths, a penalty 350
  times stiffer along it, and a time step to match; on such designs one
  sub-problem in ten ran to ``max_iter``.  With the weights every row has a
  curvature of at most 2 mu along its gradient, and x*(mu) lies within about
  |grad f| / (2 mu) of each row in x, whatever its units.  The polishes start
  from the penalty multipliers 2 mu beta_j G_j.
* ``eps_g`` = 1e-5 on the norm of grad P (NLP units); ``eps_x`` = 1e-13 on
  the length of an accepted step relative to 1 + |x| (stagnation in floating
  point; an absolute step test would stop early, since steps right after
  a restart are |a| dt^2 long).
* ``dt0`` = 0.5; the time step adapts (magnification by p = p + delta1 while
  steps are not limited [S5], halving after m consecutive gradient reversals
  [S6]).  Across phases the time step is carried over and reduced by
  sqrt(mu_old / mu_new) (the leap-frog stability limit scales with
  1/sqrt(curvature) and the penalty curvature with mu); across sub-problems
  of one problem the time step phase 0 ended with starts the next one
  (``warm_dt``): the next sub-problem of a trace has the same curvature.
* ``max_iter`` = 50000 per phase.  A failed run is retried once from x0 with
  dt0 and f scaled ten times further down (``retry``).

Accuracy: phase 2 and the polish
--------------------------------
A penalty solution with mu1 = 1e4 violates the constraints by
O(|grad f| / mu1), far from the 1e-8 casws needs.  Phase 2 (B.7) minimizes
the penalty of the active constraints alone; that pins the point only when
the equalities plus the active inequalities are at least as many as the
variables (``info["phase2"] == "pinned"``).  Otherwise phase 2 would let the
point slide along the active constraint set, so it keeps f (``"keep_f"``:
B.6 with the active inequalities penalised on both sides) or is skipped
(``"skipped: ..."``, the default, because x*(mu1) already minimises that
very function), as chosen by ``phase2_unpinned``.

The LFOPC point is finally polished on the active set it identified
(``polish=True``, ``info["polish"]``, :mod:`.polish`): Gauss-Newton on the
active constraints when they pin the point (a feasibility restoration;
compiled, in the same call as the fold), otherwise Newton on the KKT system
of the equality-constrained problem on the active set, started from the
penalty multipliers 2 mu1 c(x*(mu1)).  The polish checks the residual, the
signs of the multipliers and the inactive constraints; it corrects the
active set when needed (never revisiting a set) and, near bifurcation
points, where x*(mu1) violates more constraints than bind at x*, searches
the subsets of the constraints met.  This brings the violation to ~1e-12
and the point to the one IPOPT finds.
"""

from ...compiled import cache_dir
from .kernel import kernel_functions
from .options import PER_CALL, RAY_DELTA, LfopcOptions
from .solver import LfopcSolver

__all__ = ["LfopcSolver", "LfopcOptions", "PER_CALL", "RAY_DELTA", "cache_dir", "kernel_functions"]
