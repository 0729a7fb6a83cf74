"""tompc: constrained optimal control and MPC for robots, from Python.

The Rust framework tompc with numpy in and out:

* :class:`Model` -- URDF models and the multibody kernels (FK, frame placements and
  Jacobians, RNEA, NLE, gravity, CRBA, ABA, M^-1, RNEA/ABA derivatives, distances);
* :class:`ReachProblem`, :class:`SolverConfig` -- the Panda reach solved with iLQR, DDP,
  FDDP or ADMM from the same TOML the Rust side reads; :class:`Problem` -- a problem built
  from the Panda dynamics (with the interaction model) and residuals (built-in or written in
  Python), solved the same ways, and re-solved in an MPC loop of your own (warm starts,
  ``set_x0``, ``set_target``, ``shift``, deadlines, callbacks that stop a solve);
  :class:`MpcController` -- the MPC runtime over such a problem: ``tick(t, q, v) -> tau``;
* :class:`Controller` -- the ToMPC controller of a scenario run: ``tick(t, q, v) -> tau``;
  :func:`run_scenario` and :func:`list_scenarios` for whole scenarios, :func:`replay` for the
  3D page of a run's replay log;
* :func:`sweep` -- a sweep file's runs as Ray tasks (or on Rust's thread pool), the rows
  equal to ``tompc sweep``'s run by run.

Errors are :class:`TompcError`, or its subclasses :class:`InputError` (bad shape, NaN, bad
URDF, config or scenario) and :class:`SolverError`, with the Rust error chain as message.
"""

from . import _tompc
from ._tompc import *  # noqa: F403 (the classes, exceptions and functions of the module)
from ._tompc import __version__
from .sweeps import sweep, sweep_info

# What the native module registers is what the package exports (the stubs list it too).
__all__ = sorted(name for name in vars(_tompc) if not name.startswith("_")) + [
    "__version__",
    "sweep",
    "sweep_info",
]
