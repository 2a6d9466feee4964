"""lbcbf: certified multi-CBF safety filters (Jang & Kim, RA-L 2024) from Rust.

One CLF ``V``, translated to every free grid point ``q``, gives the CBFs
``h_q(x) = W(q) - V(x - E q)``; the switching CBF-QP keeps the state in
``C = union_q {h_q >= 0}``. Arrays are float64 numpy arrays (lists and other
dtypes are converted). Every error is an ``LbcbfError`` (a ``ValueError``).
"""

import os
from typing import Callable, List, Literal, Optional, Sequence, Tuple, TypedDict, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]

class LbcbfError(ValueError):
    """The base of every lbcbf error."""

class DynamicsError(LbcbfError):
    """A model's parameters or inputs were invalid."""

class LyapunovError(LbcbfError):
    """A CLF, the CARE or a certificate failed."""

class GeometryError(LbcbfError):
    """A world or obstacle was invalid."""

class GridError(LbcbfError):
    """The margin map could not be built or queried."""

class FilterError(LbcbfError):
    """The filter rejected its settings or a step's inputs (also: bad arguments of the binding)."""

class SimError(LbcbfError):
    """A closed-loop simulation failed."""

class MapError(LbcbfError):
    """A map file (YAML or image) or W(q) over it failed; the message names the file and field."""

class _ModelBase:
    def f(self, x: ArrayLike) -> Array:
        """The drift ``f(x)`` (length ``n``)."""
    def g(self, x: ArrayLike) -> Array:
        """The input matrix ``g(x)``, shape ``(n, m)``."""
    def dynamics(self, x: ArrayLike, u: ArrayLike) -> Array:
        """``xdot = f(x) + g(x) u``."""
    @property
    def u_min(self) -> Array:
        """Lower input bounds."""
    @property
    def u_max(self) -> Array:
        """Upper input bounds."""
    @property
    def u_eq(self) -> Array:
        """The equilibrium input (``f(0) + g(0) u_eq = 0``)."""
    @property
    def n(self) -> int:
        """State dimension."""
    @property
    def m(self) -> int:
        """Input dimension."""
    @property
    def positions(self) -> list[int]:
        """The state indices that are positions (the embedding ``E``)."""
    @property
    def name(self) -> str: ...

class Multirotor(_ModelBase):
    """The planar multirotor (paper (18)): ``x = [px, vx, py, vy, theta, omega]``, ``u = [f1, f2]``."""
    def __init__(self, *, gravity: float = 2.0, torque_gain: float = 1.0, thrust_max: float = 2.0) -> None: ...

class CartPole(_ModelBase):
    """The cart-pole (paper (24)): ``x = [p, theta, v, omega]``, ``u`` the force."""
    def __init__(self, *, m1: float = 0.3, m2: float = 0.1, l: float = 0.5, g: float = 9.81, f_m: float = 2.0) -> None: ...

class Rover(_ModelBase):
    """The ground rover (paper (25)): ``x = [px, py, v, theta]``, ``u = [a, omega]``."""
    def __init__(self, *, a_m: float = 1.0, omega_m: float = 1.0) -> None: ...
    @staticmethod
    def hardware() -> Rover:
        """The TurtleBot 3 values ``a_m = 0.18``, ``omega_m = 1.4``."""
    @property
    def a_m(self) -> float: ...
    @property
    def omega_m(self) -> float: ...

class Model(_ModelBase):
    """A user model from Python callables (slower; finite-difference LQR;
    no sampled timing or certificates). ``(n, m)`` in
    ``{(2, 1), (2, 2), (3, 2), (4, 1), (4, 2), (6, 2)}``."""
    def __init__(
        self,
        f: Callable[[Array], ArrayLike],
        g: Callable[[Array], ArrayLike],
        n: int,
        u_min: Sequence[float],
        u_max: Sequence[float],
        positions: Sequence[int],
        u_eq: Optional[Sequence[float]] = None,
    ) -> None: ...

AnyModel = Union[Multirotor, CartPole, Rover, Model]

class LqrClf:
    """``V = 1/2 x^T S x`` from the CARE of the model linearised at its equilibrium."""
    def __init__(self, model: AnyModel, Q: ArrayLike, R: ArrayLike) -> None: ...
    @property
    def S(self) -> Array: ...
    @property
    def K(self) -> Array:
        """``K = R^-1 B^T S`` (``u = u_eq - K x``)."""
    @property
    def residual(self) -> float: ...
    @property
    def n(self) -> int: ...
    def value(self, x: ArrayLike) -> float: ...
    def gradient(self, x: ArrayLike) -> Array: ...

class RoverClf:
    """The rover's CLF (paper (26))."""
    def __init__(self, *, a_m: float = 1.0, mu_v: float = 1.0, mu_theta: float = 1e-3, heading: float = 0.0) -> None: ...
    @property
    def n(self) -> int: ...
    def value(self, x: ArrayLike) -> float: ...
    def gradient(self, x: ArrayLike) -> Array: ...

AnyClf = Union[LqrClf, RoverClf]

class World:
    """Bounds, obstacles and the robot radius (the crates' JSON format)."""
    @staticmethod
    def from_json(text: str) -> World: ...
    @staticmethod
    def paper_multirotor(index: int, seed: int = 0) -> "World":
        """The paper's Section V-A world ``index`` (1..=4) for ``seed`` (``seed = 0``: the experiments' worlds)."""
    @staticmethod
    def from_map(yaml_path: Union[str, "os.PathLike[str]"], robot_radius: float, unknown_is_obstacle: bool = True, *, max_cells: int = 64_000_000) -> World:
        """A ROS map_server map (YAML + PGM/PNG); MarginMap spacing: whole map cells."""
    @property
    def map_shape(self) -> Optional[Tuple[int, int, float]]:
        """``(width, height, resolution)`` of the map, ``None`` for a JSON world."""
    def to_json(self) -> str: ...
    @property
    def bounds(self) -> Tuple[Tuple[float, float], Tuple[float, float]]: ...
    @property
    def robot_radius(self) -> float: ...
    @property
    def n_obstacles(self) -> int: ...
    @property
    def start(self) -> Optional[Tuple[float, float]]: ...
    @property
    def goal(self) -> Optional[Tuple[float, float]]: ...
    def clearance(self, p: ArrayLike) -> float: ...
    def in_collision(self, p: ArrayLike) -> bool: ...

class MarginMap:
    """The grid ``Q`` and ``W(q)`` for one CLF."""
    def __init__(
        self,
        world: World,
        clf: AnyClf,
        b: float,
        spacing: float,
        *,
        epsilon: float = 1e-6,
        inflation: Literal["exact", "inf_norm_box"] = "exact",
        alignment: Literal["cell_centers", "nodes"] = "cell_centers",
        argmax_index: Literal["hull", "branch_and_bound"] = "hull",
    ) -> None: ...
    @property
    def W(self) -> Array:
        """``W(q)`` per grid point, row-major (``<= 0``: dropped)."""
    @property
    def points(self) -> Array:
        """The grid points, shape ``(len, 2)``."""
    @property
    def kept(self) -> npt.NDArray[np.bool_]: ...
    @property
    def shape(self) -> Tuple[int, int]: ...
    def __len__(self) -> int: ...
    def h_max(self, x: ArrayLike) -> Tuple[float, int]:
        """``(max_q h_q(x), argmax index)``."""
    def h(self, x: ArrayLike, k: int) -> float: ...

class Footprint:
    """A robot's footprint as disks ``(x, y, radius)`` in its body frame."""
    def __init__(self, disks: Sequence[Tuple[float, float, float]]) -> None: ...
    @staticmethod
    def rectangle(length: float, width: float, disks: int = 3) -> Footprint: ...
    @property
    def disks(self) -> List[Tuple[float, float, float]]: ...
    @property
    def circumradius(self) -> float: ...

class HeadingLayers:
    """The margin maps of a footprint's heading layers (a ``SafetyFilter``'s map, for the rover)."""
    def __init__(
        self,
        world: World,
        clf: RoverClf,
        footprint: Footprint,
        b: float,
        spacing: float,
        *,
        layers: int = 16,
        epsilon: float = 1e-6,
    ) -> None: ...
    @property
    def headings(self) -> List[float]: ...
    @property
    def kept(self) -> List[int]: ...

class StepInfo(TypedDict):
    status: Literal["nominal", "modified", "fallback"]
    index: int
    h: float
    h_max: Optional[float]
    switched: bool
    nu: float
    guaranteed: bool
    q: Tuple[float, float]
    layer: Optional[int]

class BatchInfo(TypedDict):
    status: npt.NDArray[np.int8]
    index: npt.NDArray[np.int64]
    h: Array

class SimResult(TypedDict):
    t: Array
    x: Array
    u: Array
    h: Array
    collision_time: Optional[float]
    dense_min_h: float

class SafetyFilter:
    """The switching multi-CBF safety filter (paper (10))."""
    def __init__(
        self,
        model: AnyModel,
        clf: AnyClf,
        margin_map: Union[MarginMap, HeadingLayers],
        gamma: float = 1.0,
        delta_t: float = 0.0,
        selection: Literal["max_h", "hysteresis", "least_intervention"] = "max_h",
        *,
        eta: float = 0.0,
        window: int = 2,
        period: float = 0.0,
        delay: float = 0.0,
        lag: float = 0.0,
        slew: float = 0.0,
        lookahead: float = 0.0,
        model_error: Optional[Sequence[float]] = None,
        fallback: Literal["ascent", "brake"] = "ascent",
    ) -> None: ...
    def step(self, t: float, x: ArrayLike, u_ref: ArrayLike) -> Tuple[Array, StepInfo]: ...
    @overload
    def step_batch(
        self, t: float, X: ArrayLike, U_ref: ArrayLike, return_info: Literal[False] = False, errors: Literal["raise", "nan"] = "raise"
    ) -> Array: ...
    @overload
    def step_batch(
        self, t: float, X: ArrayLike, U_ref: ArrayLike, return_info: Literal[True], errors: Literal["raise", "nan"] = "raise"
    ) -> Tuple[Array, BatchInfo]: ...
    def set_scan(self, hits: ArrayLike, rho: float) -> int:
        """Replaces the margin map's range-sensor layer with the returns ``hits`` (``(k, 2)``, world points [m]) as disks of radius ``rho``; returns the number of grid points recomputed."""
    def reset(self) -> None: ...
    @property
    def active(self) -> Optional[int]: ...
    @property
    def n(self) -> int: ...
    @property
    def m(self) -> int: ...
    def simulate(
        self,
        world: World,
        x0: ArrayLike,
        u_ref: ArrayLike,
        horizon: float,
        rate_hz: Optional[float] = None,
        rtol: float = 1e-9,
        atol: float = 1e-9,
    ) -> SimResult: ...

def cbf_qp(a: ArrayLike, c: float, u_ref: ArrayLike, u_min: ArrayLike, u_max: ArrayLike) -> Tuple[Array, bool]:
    """``min |u - u_ref|^2`` s.t. ``a . u >= c``, ``u_min <= u <= u_max`` (exact, ``m <= 3``)."""

def certify(
    model: AnyModel,
    clf: AnyClf,
    b: float,
    *,
    max_boxes: int = 20_000_000,
    time_budget: float = 300.0,
    box: Optional[Tuple[Sequence[float], Sequence[float]]] = None,
) -> dict:
    """The region-of-attraction certificate: ``{"outcome": "certified" | "counterexample" | "inconclusive", ...}``."""
