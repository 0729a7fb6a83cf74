"""Type stubs of tompc (the native module tompc._tompc)."""

from os import PathLike
from typing import Any, Callable, Literal, Sequence, final

import numpy as np
import numpy.typing as npt

from .sweeps import sweep as sweep
from .sweeps import sweep_info as sweep_info

__version__: str

__all__ = [
    "Controller",
    "InputError",
    "Model",
    "MpcController",
    "Obstacle",
    "Problem",
    "ReachProblem",
    "SolveResult",
    "SolverConfig",
    "SolverError",
    "TompcError",
    "__version__",
    "list_scenarios",
    "replay",
    "run_scenario",
    "sweep",
    "sweep_info",
]

_ArrayLike = npt.ArrayLike
_Vector = npt.NDArray[np.float64]
_Matrix = npt.NDArray[np.float64]
_Frame = str | int
_ReferenceName = Literal["local_world_aligned", "local", "world"]
_Wrench = tuple[_Frame, _ArrayLike] | tuple[_Frame, _ArrayLike, _ReferenceName]

class TompcError(Exception):
    """Base class of every error raised by tompc."""

class InputError(TompcError):
    """Bad input: wrong shape or length, NaN/inf, unknown name, bad URDF, config or scenario."""

class SolverError(TompcError):
    """A solver failed (no finite iterate, singular model, backend failure)."""

@final
class Model:
    """A fixed-base rigid-body model (from URDF) and its workspace.

    Spatial vectors and Jacobian rows are ordered (linear, angular), as in Pinocchio.
    """

    @staticmethod
    def from_urdf(path: str | PathLike[str]) -> Model:
        """Loads a URDF file (fixed joints merged; inertias checked)."""
    @staticmethod
    def from_urdf_string(urdf: str) -> Model:
        """Builds a model from URDF text."""
    @staticmethod
    def panda() -> Model:
        """The repository's Franka Panda (7 arm joints, fingers locked)."""
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def name(self) -> str: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def frame_names(self) -> list[str]: ...
    @property
    def geometry_names(self) -> list[str]: ...
    @property
    def lower_limits(self) -> _Vector: ...
    @property
    def upper_limits(self) -> _Vector: ...
    @property
    def velocity_limits(self) -> _Vector: ...
    @property
    def effort_limits(self) -> _Vector: ...
    @property
    def gravity(self) -> _Vector: ...
    @property
    def total_mass(self) -> float: ...
    def frame_id(self, name: str) -> int: ...
    def summary(self) -> str: ...
    def frame_placement(self, q: _ArrayLike, frame: _Frame) -> _Matrix:
        """World placement (4x4 homogeneous transform) of `frame` at `q`."""
    def frame_placements(self, q: _ArrayLike) -> npt.NDArray[np.float64]:
        """World placements of every frame, shape (nframes, 4, 4)."""
    def frame_jacobian(
        self, q: _ArrayLike, frame: _Frame, reference: _ReferenceName = "local_world_aligned"
    ) -> _Matrix:
        """Jacobian (6 x nv) of `frame` at `q`."""
    def rnea(
        self, q: _ArrayLike, v: _ArrayLike, a: _ArrayLike, fext: Sequence[_Wrench] | None = None
    ) -> _Vector:
        """Inverse dynamics tau = M a + C v + g - sum J^T F."""
    def nonlinear_effects(self, q: _ArrayLike, v: _ArrayLike) -> _Vector: ...
    def generalized_gravity(self, q: _ArrayLike) -> _Vector: ...
    def crba(self, q: _ArrayLike) -> _Matrix:
        """Mass matrix M(q) (nv x nv)."""
    def aba(
        self, q: _ArrayLike, v: _ArrayLike, tau: _ArrayLike, fext: Sequence[_Wrench] | None = None
    ) -> _Vector:
        """Forward dynamics (joint accelerations)."""
    def compute_minverse(self, q: _ArrayLike) -> _Matrix: ...
    def rnea_derivatives(
        self, q: _ArrayLike, v: _ArrayLike, a: _ArrayLike, fext: Sequence[_Wrench] | None = None
    ) -> tuple[_Matrix, _Matrix]:
        """(dtau/dq, dtau/dv)."""
    def aba_derivatives(
        self, q: _ArrayLike, v: _ArrayLike, tau: _ArrayLike, fext: Sequence[_Wrench] | None = None
    ) -> tuple[_Matrix, _Matrix, _Matrix]:
        """(dqdd/dq, dqdd/dv, dqdd/dtau = M^-1)."""
    def kinetic_energy(self, q: _ArrayLike, v: _ArrayLike) -> float: ...
    def potential_energy(self, q: _ArrayLike) -> float: ...
    def distances(
        self, q: _ArrayLike, obstacles: Sequence[Obstacle], self_collision: bool = False
    ) -> dict[str, Any]:
        """Signed distances and their Jacobians: keys distance, jacobian, point_a, point_b,
        normal, pairs."""
    def _rust_rnea_seconds(self, q: _ArrayLike, v: _ArrayLike, a: _ArrayLike, n: int) -> float: ...

@final
class Obstacle:
    """An obstacle for Model.distances (world pose; capsules and cylinders along local z)."""

    @staticmethod
    def sphere(radius: float, position: _ArrayLike, name: str = "sphere") -> Obstacle: ...
    @staticmethod
    def box(
        half_extents: _ArrayLike,
        position: _ArrayLike,
        rotation: _ArrayLike | None = None,
        name: str = "box",
    ) -> Obstacle: ...
    @staticmethod
    def capsule(
        radius: float,
        half_length: float,
        position: _ArrayLike,
        rotation: _ArrayLike | None = None,
        name: str = "capsule",
    ) -> Obstacle: ...
    @staticmethod
    def cylinder(
        radius: float,
        half_length: float,
        position: _ArrayLike,
        rotation: _ArrayLike | None = None,
        name: str = "cylinder",
    ) -> Obstacle: ...
    @property
    def name(self) -> str: ...
    @property
    def pose(self) -> _Matrix: ...

@final
class SolverConfig:
    """The [admm], [shooting] and [qp] sections of a solver TOML, as the Rust side reads them."""

    def __new__(cls) -> SolverConfig:
        """The defaults: FDDP, the dense backend, the interior-point mode (`mode = "paper"`
        in [admm] gives the paper's scheme, `"linearized"` the linearized ADMM)."""
        ...
    @staticmethod
    def from_toml(text: str) -> SolverConfig: ...
    @staticmethod
    def from_file(path: str | PathLike[str]) -> SolverConfig: ...
    @property
    def shooting(self) -> str: ...
    @property
    def qp_backend(self) -> str: ...

@final
class ReachProblem:
    """The Panda reach of the Crocoddyl comparison, optionally with the constrained reach's
    bounds."""

    def __new__(
        cls,
        horizon: int = 30,
        bounds: Literal["speed", "torque", "position", "mixed"] | None = None,
        model: Model | None = None,
        frame: str = "panda_hand",
        target: _ArrayLike | None = None,
        q0: _ArrayLike | None = None,
        dt: float = 0.05,
        integrator: Literal["semi_implicit_euler", "explicit_euler"] = "semi_implicit_euler",
        scaling: Literal["running_times_dt", "none"] = "running_times_dt",
    ) -> ReachProblem: ...
    @property
    def horizon(self) -> int: ...
    @property
    def nx(self) -> int: ...
    @property
    def nu(self) -> int: ...
    def solve(
        self,
        method: Literal["fddp", "ddp", "ilqr", "admm"] = "fddp",
        config: SolverConfig | None = None,
        max_iterations: int | None = None,
        callback: Callable[[dict[str, Any]], bool | None] | None = None,
    ) -> SolveResult: ...
    def cost(self, xs: _ArrayLike, us: _ArrayLike) -> float: ...

@final
class Problem:
    """An optimal-control problem from the built-in dynamics and residuals (or residuals
    written in Python), built once and solved many times: the problem and the shooting
    solver are kept between solves, and `set_x0`, `set_target`, `set_weight` and `shift`
    edit them in place (the MPC pattern). A solve starts cold (x0 everywhere, u = g(q0))
    unless given `init_xs`/`init_us` or `warm=True` (the last solution, shifted by `shift`)."""

    def __new__(
        cls,
        model: Model | None = None,
        horizon: int = 30,
        dt: float = 0.05,
        integrator: Literal["semi_implicit_euler", "explicit_euler"] = "semi_implicit_euler",
        q0: _ArrayLike | None = None,
        v0: _ArrayLike | None = None,
        interaction: dict[str, Any] | None = None,
        obstacles: Sequence[Obstacle] | None = None,
    ) -> Problem: ...
    def add_cost(
        self,
        name: str,
        residual: Literal[
            "placement",
            "joint_velocity",
            "control",
            "gravity_compensated_control",
            "force",
            "distance",
        ],
        weight: float = 1.0,
        terminal: bool = False,
        frame: _Frame | None = None,
        target: _ArrayLike | None = None,
        reference: _ArrayLike | None = None,
        weights: _ArrayLike | None = None,
        barrier: tuple[_ArrayLike, _ArrayLike] | None = None,
    ) -> int:
        """Adds a cost term; returns its handle (for set_target / set_weight)."""
    def add_python_residual(
        self,
        name: str,
        residual: Callable[[_Vector, _Vector], _ArrayLike],
        dim: int,
        jacobian: Callable[[_Vector, _Vector], _ArrayLike] | None = None,
        weight: float = 1.0,
        terminal: bool = False,
        weights: _ArrayLike | None = None,
    ) -> int:
        """Adds the term 1/2 weight sum w_i r_i^2 of `residual(x, u) -> (dim,)` (u has length
        0 at the terminal knot), with `jacobian(x, u) -> (dim, nx + len(u))` or central
        differences; returns its handle. A wrong shape is a ValueError naming the term."""
    def add_bounds(
        self,
        state: Sequence[tuple[int, float, float]] | None = None,
        control: Sequence[tuple[int, float, float]] | None = None,
    ) -> None: ...
    def set_x0(self, x0: _ArrayLike) -> None:
        """Sets the initial state x0 = (q, v) for the next solves."""
    @property
    def x0(self) -> _Vector: ...
    def set_target(self, term: str | int, target: _ArrayLike, knot: int | None = None) -> None:
        """Sets a term's target (4x4 for a placement, the reference vector otherwise) at
        every knot of it or at `knot` only; `term` is a name (every term of that name) or a
        handle."""
    def target(self, term: str | int, knot: int | None = None) -> _Vector | _Matrix | None: ...
    def set_weight(self, term: str | int, weight: float) -> None: ...
    def shift(self) -> None:
        """Moves the stored solution and the per-knot targets one knot ahead (last repeated)."""
    @property
    def warm_start(self) -> tuple[_Matrix, _Matrix] | None:
        """(xs, us) where solve(warm=True) starts, or None before the first solve."""
    @property
    def costs(self) -> list[tuple[str, str, float, bool]]: ...
    @property
    def horizon(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def nx(self) -> int: ...
    @property
    def nu(self) -> int: ...
    def solve(
        self,
        method: Literal["fddp", "ddp", "ilqr", "admm"] = "fddp",
        config: SolverConfig | None = None,
        max_iterations: int | None = None,
        callback: Callable[[dict[str, Any]], bool | None] | None = None,
        init_xs: _ArrayLike | None = None,
        init_us: _ArrayLike | None = None,
        warm: bool = False,
        deadline: float | None = None,
    ) -> SolveResult:
        """Solves from init_xs/init_us, else (warm=True) the last solution, else cold;
        `deadline` in seconds (status 'deadline'); the callback returning False stops it."""
    def cost(self, xs: _ArrayLike, us: _ArrayLike) -> float: ...

@final
class SolveResult:
    """The outcome of ReachProblem.solve."""

    @property
    def method(self) -> str: ...
    @property
    def status(self) -> str: ...
    @property
    def converged(self) -> bool: ...
    @property
    def cost(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def xs(self) -> _Matrix: ...
    @property
    def us(self) -> _Matrix: ...
    @property
    def gains(self) -> npt.NDArray[np.float64] | None: ...
    @property
    def log(self) -> list[dict[str, Any]]: ...
    @property
    def report(self) -> dict[str, Any]: ...
    @property
    def z(self) -> list[list[float] | None] | None: ...
    @property
    def multipliers(self) -> list[list[float] | None] | None: ...

@final
class Controller:
    """The ToMPC controller of a scenario run at the plant rate."""

    def __new__(
        cls,
        scenario: str | None = None,
        run: int | None = None,
        file: str | PathLike[str] | None = None,
        realtime: bool = False,
        mpc_period: float | None = None,
        deadline: float | None = None,
        latency_compensation: bool | None = None,
    ) -> Controller: ...
    def tick(
        self, t: float, q: _ArrayLike, v: _ArrayLike, obstacles: _ArrayLike | None = None
    ) -> _Vector:
        """The torque to apply for the measured state (q, v) at time t."""
    def hold(self) -> _Vector:
        """Gravity compensation at the last accepted q (after a refused input)."""
    def command(self) -> dict[str, Any]: ...
    def last_report(self) -> dict[str, Any] | None: ...
    def stats(self) -> dict[str, Any]: ...
    def close(self) -> None:
        """Stops the MPC worker (real-time controllers) and waits for it."""
    def mpc_due(self, t: float) -> bool: ...
    @property
    def info(self) -> dict[str, Any]: ...
    @property
    def nv(self) -> int: ...
    def _rust_tick_seconds(self, ts: _ArrayLike, qs: _ArrayLike, vs: _ArrayLike) -> _Vector: ...

@final
class MpcController:
    """The MPC of a Problem of your own at the plant rate (a copy of the problem as it
    stands): tick(t, q, v) -> tau = u_k + K_k (x - x_k) from the last call's plan."""

    def __new__(
        cls,
        problem: Problem,
        method: Literal["fddp", "ddp", "ilqr", "admm"] = "fddp",
        config: SolverConfig | None = None,
        mpc_period: float | None = None,
        plant_dt: float = 0.001,
        max_iterations: int | None = None,
        deadline: float | None = None,
        first_call_iterations: int = 100,
    ) -> MpcController: ...
    def tick(self, t: float, q: _ArrayLike, v: _ArrayLike) -> _Vector:
        """The torque to apply for the measured state (q, v) at time t."""
    def hold(self) -> _Vector: ...
    def mpc_due(self, t: float) -> bool: ...
    def set_target(self, term: str | int, target: _ArrayLike, knot: int | None = None) -> None:
        """A term's target for the next calls (knot k of a call at t_call + k dt)."""
    def set_weight(self, term: str | int, weight: float) -> None: ...
    def plan(self) -> tuple[_Matrix, _Matrix]:
        """(xs, us) of the last MPC call."""
    def command(self) -> dict[str, Any]: ...
    def last_report(self) -> dict[str, Any] | None: ...
    def stats(self) -> dict[str, Any]: ...
    @property
    def nv(self) -> int: ...
    @property
    def horizon(self) -> int: ...

def list_scenarios() -> list[tuple[str, str, str]]:
    """The shipped scenarios: (name, file, description)."""

def run_scenario(
    scenario: str | None = None,
    file: str | PathLike[str] | None = None,
    duration: float | None = None,
    out_dir: str | PathLike[str] | None = None,
) -> list[dict[str, Any]]:
    """Runs a scenario in closed loop with tompc's plant; the summary rows as dicts."""

def replay(
    log: str | PathLike[str],
    out: str | PathLike[str] | None = None,
    file: str | PathLike[str] | None = None,
) -> str:
    """Writes the 3D replay page of a replay log (replay.json); returns the page's path."""
