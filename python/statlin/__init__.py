"""statlin: robust motion planning by statistical linearization.

    import statlin
    cfg = statlin.config("linear_oscillator", nodes=20)
    sol = statlin.solve(cfg)
    sol.save("out/lo")                      # what `statlin solve --out out/lo` writes
    mc = statlin.monte_carlo(sol, samples=1000)

The API is documented in docs/python.md. Bad input raises ValueError with the
message the command line prints; a solve that does not converge raises
ConvergenceError carrying its last iterate; Ctrl-C raises KeyboardInterrupt.
"""
from ._statlin import version as __version__
from ._api import (
    Config,
    ConvergenceError,
    MonteCarlo,
    Path,
    Simulation,
    Solution,
    SolverError,
    config,
    continue_path,
    load,
    monte_carlo,
    problem_info,
    problems,
    simulate,
    solve,
    sweep,
)

__all__ = [
    "__version__",
    "Config",
    "ConvergenceError",
    "MonteCarlo",
    "Path",
    "Simulation",
    "Solution",
    "SolverError",
    "config",
    "continue_path",
    "load",
    "monte_carlo",
    "problem_info",
    "problems",
    "simulate",
    "solve",
    "sweep",
]
