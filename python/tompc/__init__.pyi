"""Type stubs of tompc (the native module tompc._tompc)."""

from os import PathLike
from typing import Any, Literal, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Vector = npt.NDArray[np.float64]
Matrix = npt.NDArray[np.float64]
Frame = str | int
ReferenceName = Literal["local_world_aligned", "local", "world"]
Wrench = tuple[Frame, ArrayLike] | tuple[Frame, ArrayLike, ReferenceName]

class TompcError(Exception):
    """Base class of every error raised by tompc."""

class InputError(TompcError):
    """Bad input: wrong shape or length, NaN/inf, unknown name, bad URDF, config or scenario."""

class SolverError(TompcError):
    """A solver failed (no finite iterate, singular model, backend failure)."""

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
    def lower_limits(self) -> Vector: ...
    @property
    def upper_limits(self) -> Vector: ...
    @property
    def velocity_limits(self) -> Vector: ...
    @property
    def effort_limits(self) -> Vector: ...
    @property
    def gravity(self) -> Vector: ...
    @property
    def total_mass(self) -> float: ...
    def frame_id(self, name: str) -> int: ...
    def summary(self) -> str: ...
    def frame_placement(self, q: ArrayLike, frame: Frame) -> Matrix:
        """World placement (4x4 homogeneous transform) of `frame` at `q`."""
    def frame_placements(self, q: ArrayLike) -> npt.NDArray[np.float64]:
        """World placements of every frame, shape (nframes, 4, 4)."""
    def frame_jacobian(
        self, q: ArrayLike, frame: Frame, reference: ReferenceName = "local_world_aligned"
    ) -> Matrix:
        """Jacobian (6 x nv) of `frame` at `q`."""
    def rnea(
        self, q: ArrayLike, v: ArrayLike, a: ArrayLike, fext: Sequence[Wrench] | None = None
    ) -> Vector:
        """Inverse dynamics tau = M a + C v + g - sum J^T F."""
    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> Vector: ...
    def generalized_gravity(self, q: ArrayLike) -> Vector: ...
    def crba(self, q: ArrayLike) -> Matrix:
        """Mass matrix M(q) (nv x nv)."""
    def aba(
        self, q: ArrayLike, v: ArrayLike, tau: ArrayLike, fext: Sequence[Wrench] | None = None
    ) -> Vector:
        """Forward dynamics (joint accelerations)."""
    def compute_minverse(self, q: ArrayLike) -> Matrix: ...
    def rnea_derivatives(
        self, q: ArrayLike, v: ArrayLike, a: ArrayLike, fext: Sequence[Wrench] | None = None
    ) -> tuple[Matrix, Matrix]:
        """(dtau/dq, dtau/dv)."""
    def aba_derivatives(
        self, q: ArrayLike, v: ArrayLike, tau: ArrayLike, fext: Sequence[Wrench] | None = None
    ) -> tuple[Matrix, Matrix, Matrix]:
        """(dqdd/dq, dqdd/dv, dqdd/dtau = M^-1)."""
    def kinetic_energy(self, q: ArrayLike, v: ArrayLike) -> float: ...
    def potential_energy(self, q: ArrayLike) -> float: ...
    def distances(
        self, q: ArrayLike, obstacles: Sequence[Obstacle], self_collision: bool = False
    ) -> dict[str, Any]:
        """Signed distances and their Jacobians: keys distance, jacobian, point_a, point_b,
        normal, pairs."""
    def _rust_rnea_seconds(self, q: ArrayLike, v: ArrayLike, a: ArrayLike, n: int) -> float: ...

class Obstacle:
    """An obstacle for Model.distances (world pose; capsules and cylinders along local z)."""

    @staticmethod
    def sphere(radius: float, position: ArrayLike, name: str = "sphere") -> Obstacle: ...
    @staticmethod
    def box(
        half_extents: ArrayLike,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        name: str = "box",
    ) -> Obstacle: ...
    @staticmethod
    def capsule(
        radius: float,
        half_length: float,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        name: str = "capsule",
    ) -> Obstacle: ...
    @staticmethod
    def cylinder(
        radius: float,
        half_length: float,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        name: str = "cylinder",
    ) -> Obstacle: ...
    @property
    def name(self) -> str: ...
    @property
    def pose(self) -> Matrix: ...

class SolverConfig:
    """The [admm], [shooting] and [qp] sections of a solver TOML, as the Rust side reads them."""

    def __init__(self) -> None: ...
    @staticmethod
    def from_toml(text: str) -> SolverConfig: ...
    @staticmethod
    def from_file(path: str | PathLike[str]) -> SolverConfig: ...
    @property
    def shooting(self) -> str: ...
    @property
    def qp_backend(self) -> str: ...

class ReachProblem:
    """The Panda reach of issue 5, optionally with issue 20's bounds."""

    def __init__(
        self,
        horizon: int = 30,
        bounds: Literal["speed", "torque", "position", "mixed"] | None = None,
        model: Model | None = None,
        frame: str = "panda_hand",
        target: ArrayLike | None = None,
        q0: ArrayLike | None = None,
        dt: float = 0.05,
        integrator: Literal["semi_implicit_euler", "explicit_euler"] = "semi_implicit_euler",
        scaling: Literal["running_times_dt", "none"] = "running_times_dt",
    ) -> None: ...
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
    ) -> SolveResult: ...
    def cost(self, xs: ArrayLike, us: ArrayLike) -> float: ...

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
    def xs(self) -> Matrix: ...
    @property
    def us(self) -> Matrix: ...
    @property
    def gains(self) -> npt.NDArray[np.float64] | None: ...
    @property
    def log(self) -> list[dict[str, Any]]: ...
    @property
    def report(self) -> dict[str, Any]: ...

class Controller:
    """The ToMPC controller of a scenario run at the plant rate."""

    def __init__(
        self,
        scenario: str | None = None,
        run: int | None = None,
        file: str | PathLike[str] | None = None,
    ) -> None: ...
    def tick(
        self, t: float, q: ArrayLike, v: ArrayLike, obstacles: ArrayLike | None = None
    ) -> Vector:
        """The torque to apply for the measured state (q, v) at time t."""
    def hold(self) -> Vector:
        """Gravity compensation at the last accepted q (after a refused input)."""
    def command(self) -> dict[str, Any]: ...
    def last_report(self) -> dict[str, Any] | None: ...
    def stats(self) -> dict[str, Any]: ...
    def mpc_due(self, t: float) -> bool: ...
    @property
    def info(self) -> dict[str, Any]: ...
    @property
    def nv(self) -> int: ...
    def _rust_tick_seconds(self, ts: ArrayLike, qs: ArrayLike, vs: ArrayLike) -> Vector: ...

def list_scenarios() -> list[tuple[str, str, str]]:
    """The shipped scenarios: (name, file, description)."""

def run_scenario(
    scenario: str | None = None,
    file: str | PathLike[str] | None = None,
    duration: float | None = None,
    out_dir: str | PathLike[str] | None = None,
) -> list[dict[str, Any]]:
    """Runs a scenario in closed loop with tompc's plant; the summary rows as dicts."""
