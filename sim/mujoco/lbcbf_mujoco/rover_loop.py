"""Closed loops of ``lbcbf.SafetyFilter`` on the MuJoCo rover: a planner's
reference, the filter at the control rate on the measured state, the
node's speed mapping, the base driver, and the ground truth.

The filter never sees MuJoCo's internals: it gets the body's pose and
forward speed (odometry) and, with ``scan``, LiDAR returns; its ``h`` is
evaluated on MuJoCo's states at every physics step."""

from __future__ import annotations

import dataclasses

import numpy as np

import lbcbf

from .episode import Episode
from . import maps, planner as astar, rover

A_MAX = 0.18  # Rover.hardware(): |a| <= 0.18 m/s^2, |omega| <= 1.4 rad/s
OMEGA_MAX = 1.4
V_MAX = 0.22  # the Burger's top speed


@dataclasses.dataclass
class Told:
    """What the filter is told about the plant."""

    rate_hz: float = 50.0
    delay: float = 0.0
    lag: float = 0.0
    # the command's slew limit (lbcbf's TimingSettings::slew; 0: none)
    slew: float = 0.0
    # bound on |xdot - f - g u| per state component (x, y, v, theta)
    model_error: tuple[float, float, float, float] | None = None
    # bound on the people's walking speed [m/s] (0: none told): the LiDAR
    # returns the map does not explain are grown by how far a person walks
    # while the robot brakes from its speed (``walk_margin``)
    person_speed: float = 0.0

    def walk_margin(self, speed: float = V_MAX) -> float:
        """How far a person walking at ``person_speed`` gets while the robot
        stops from ``speed`` at full deceleration, after the command's
        latency (the delay and one period) and a scan period [m]: a return
        grown by it keeps the robot where it can stop before that person
        reaches it, so a person who walks on into the robot meets it at
        rest."""
        return self.person_speed * (speed / A_MAX + self.delay + 1.0 / self.rate_hz + 1.0 / SCAN_HZ)


class MapFilter:
    """The filter's side of a map: the world, ``W(q)`` and the filter."""

    def __init__(self, yaml_path, told: Told, b: float = 0.1, spacing: float | None = None):
        self.model = lbcbf.Rover.hardware()
        self.clf = lbcbf.RoverClf(a_m=self.model.a_m)
        self.world = lbcbf.World.from_map(str(yaml_path), robot_radius=rover.ROBOT_RADIUS)
        res = self.world.map_shape[2]
        # branch and bound: a scan changes W every 0.1 s, which the hull index
        # would rebuild whole (see lbcbf.MarginMap)
        self.mm = lbcbf.MarginMap(self.world, self.clf, b=b, spacing=spacing or res, argmax_index="branch_and_bound")
        self.told = told
        self.yaml_path = str(yaml_path)
        self._astar = None
        self._explained = None

    def unexplained(self, hits: np.ndarray) -> np.ndarray:
        """The returns the map does not explain: those farther than
        ``EXPLAINED`` from every obstacle cell (the map's cells are in
        ``W(q)`` already; what is left is people and anything moved)."""
        if self._explained is None:
            m = maps.load(self.yaml_path)
            self._explained = (m, astar.inflate(m, EXPLAINED + m.resolution))
        m, near = self._explained
        h, w = near.shape
        cols = np.floor((hits[:, 0] - m.origin[0]) / m.resolution).astype(int)
        rows = h - 1 - np.floor((hits[:, 1] - m.origin[1]) / m.resolution).astype(int)
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        keep = np.ones(len(hits), dtype=bool)
        keep[inside] = ~near[rows[inside], cols[inside]]
        return hits[keep]

    def astar(self) -> astar.AStar:
        """A* on the same map, inflated by the protected disk and 5 cm
        (built on first use)."""
        if self._astar is None:
            self._astar = astar.AStar(maps.load(self.yaml_path), rover.ROBOT_RADIUS + 0.05)
        return self._astar

    def filter(self) -> lbcbf.SafetyFilter:
        t = self.told
        me = None if t.model_error is None else list(t.model_error)
        return lbcbf.SafetyFilter(
            self.model, self.clf, self.mm, gamma=1.0, period=1.0 / t.rate_hz, delay=t.delay, lag=t.lag, slew=t.slew, model_error=me
        )


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _reframe(points: np.ndarray, true: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """World points seen from the pose ``true``, placed as a robot that
    believes it is at ``estimate`` places them."""
    c = _wrap(estimate[3] - true[3])
    rot = np.array([[np.cos(c), -np.sin(c)], [np.sin(c), np.cos(c)]])
    return (points - true[:2]) @ rot.T + estimate[:2]


def random_start(mf: MapFilter, rng: np.random.Generator, margin: float = 0.02) -> np.ndarray:
    """A pose at rest whose ``h`` exceeds ``margin`` (inside ``C``)."""
    (lo, hi) = mf.world.bounds
    for _ in range(100000):
        p = rng.uniform(lo, hi)
        th = rng.uniform(-np.pi, np.pi)
        x = np.array([p[0], p[1], 0.0, th])
        if mf.mm.h_max(x)[0] > margin:
            return x
    raise RuntimeError("no start inside C")


def run(
    mf: MapFilter,
    obstacles: np.ndarray,
    seed: int,
    filtered: bool = True,
    seconds: float = 25.0,
    planner: str = "straight",
    servo: rover.Servo | None = None,
    driver: rover.Driver | None = None,
    trace: dict | None = None,
    people: int = 0,
    scan: bool = False,
    odometry: Odometry | None = None,
) -> Episode:
    """One seeded episode. ``planner``: ``"straight"`` drives at full
    acceleration towards random goals across the map, through whatever
    stands between (with a slow weave); ``"waypoints"`` the same towards
    random free points near the robot; ``"astar"`` follows A* paths on
    the static map (``planner.AStar``) to random reachable goals, steering
    at a point 0.3 m ahead. ``people`` walkers cross the map
    at 0.2-0.4 m/s on seeded straight paths, back and forth, regardless of
    the robot; with ``scan`` the filter sees them (and everything else)
    only through a 360-beam LiDAR at 10 Hz (``SafetyFilter.set_scan``,
    returns as disks of ``SCAN_RHO``; told a ``person_speed``, the returns
    the map does not explain, grown by ``Told.walk_margin``). ``trace``, if given, receives the
    plant's state at every physics step (``"t"``, ``"x"``) and the
    setpoints sent (``"cmd"``: time, speed, turn rate). ``odometry``, if
    given, is what the filter and the planner see instead of the body's
    pose and speed (noise and drift, ``Odometry``); ``h`` and contacts are
    always MuJoCo's."""
    rng = np.random.default_rng(seed)
    x0 = random_start(mf, rng)
    # the walkers and the range noise draw from their own stream: the same
    # in the filtered and the unfiltered run of a seed
    side = np.random.default_rng([seed, 1])
    walkers = [_walker(mf, side, x0[:2]) for _ in range(people)]
    sim = rover.RoverSim(
        obstacles, np.array([x0[0], x0[1], x0[3]]), servo=servo, driver=driver, people=people
    )
    for k, w in enumerate(walkers):
        sim.move_person(k, w.at(0.0))
    f = mf.filter() if filtered else None
    (lo, hi) = mf.world.bounds
    period = 1.0 / mf.told.rate_hz

    path = None

    def new_goal(p):
        nonlocal path
        if planner == "waypoints":
            return np.clip(p + rng.uniform(-1.5, 1.5, 2), lo, hi)
        if planner == "astar":
            for _ in range(200):
                g = rng.uniform(lo, hi)
                path = mf.astar().path(p, g)
                if path is not None and len(path) > 1:
                    return g
            path = None
        return rng.uniform(lo, hi)

    odo = None if odometry is None else odometry.start(np.random.default_rng([seed, 2]))
    goal = new_goal(x0[:2])
    goals = 0
    v_c = 0.0
    min_h = np.inf
    contact_t = None
    u_prev = None
    variation = 0.0
    fallbacks = unguaranteed = 0
    weave = rng.uniform(0.3, 0.9)

    if trace is not None:
        trace.update(t=[], x=[], cmd=[])

    contact_speed = 0.0

    def each(s):
        nonlocal min_h, contact_t, contact_speed
        for k, w in enumerate(walkers):
            s.move_person(k, w.at(s.t))
        x = s.state()
        if trace is not None:
            trace["t"].append(s.t)
            trace["x"].append(x)
        if contact_t is None and s.contact():
            contact_t, contact_speed = s.t, abs(float(x[2]))
        min_h = min(min_h, mf.mm.h_max(x)[0])

    min_clear = sim.clearance()
    steps = int(round(seconds / period))
    for k in range(steps):
        t = k * period
        x = sim.state() if odo is None else odo.measure(sim.state(), sim.t)
        if np.linalg.norm(goal - x[:2]) < 0.25:
            goals += 1
            goal = new_goal(x[:2])
        aim = goal
        if path is not None:
            aim, path = astar.look_ahead(path, x[:2], 0.3)
        bearing = np.arctan2(aim[1] - x[1], aim[0] - x[0])
        omega_ref = np.clip(2.0 * _wrap(bearing - x[3]) + 0.8 * np.sin(weave * t), -OMEGA_MAX, OMEGA_MAX)
        a_ref = np.clip((V_MAX - v_c) / period, -A_MAX, A_MAX)
        u_ref = np.array([a_ref, omega_ref])
        if abs(v_c - x[2]) > 0.05:  # the node's resync
            v_c = float(x[2])
        if f is not None and scan and k % int(round(mf.told.rate_hz / SCAN_HZ)) == 0:
            hits = sim.scan(360, 3.5, 0.01, side)
            if odo is not None:
                # the returns placed from the estimated pose, as a robot does
                hits = _reframe(hits, sim.state(), x)
            if mf.told.person_speed > 0.0:
                f.set_scan(mf.unexplained(hits), SCAN_RHO + mf.told.walk_margin(abs(float(x[2]))))
            else:
                f.set_scan(hits, SCAN_RHO)
        if f is not None:
            u, info = f.step(t, x, u_ref)
            fallbacks += info["status"] == "fallback"
            unguaranteed += not info["guaranteed"]
        else:
            u = u_ref
        if u_prev is not None:
            variation += float(np.abs(u - u_prev).sum())
        u_prev = u
        v_c = float(np.clip(v_c + u[0] * period, -V_MAX, V_MAX))
        sim.send(v_c, u[1])
        if trace is not None:
            trace["cmd"].append((sim.t, v_c, float(u[1])))
        sim.step(period, each)
        if k % 5 == 0:
            min_clear = min(min_clear, sim.clearance(), sim.people_clearance())
        if contact_t is not None:
            break
    return Episode(
        seed=seed,
        filtered=filtered,
        contact_time=contact_t,
        min_clearance=float(min_clear),
        min_h=float(min_h),
        goals=goals,
        duration=sim.t,
        input_variation=variation / max(sim.t, 1e-9),
        fallbacks=fallbacks,
        unguaranteed=unguaranteed,
        contact_speed=contact_speed,
    )


@dataclasses.dataclass
class Odometry:
    """What a wheel-odometry estimate adds to the body's state ``(x, y, v,
    theta)``: white noise of standard deviation ``noise`` per component
    [m, m, m/s, rad] at every reading, and a drift: a constant velocity
    error of magnitude ``drift`` [m/s] in a seeded direction in the plane
    and ``yaw_drift`` [rad/s] in the heading, growing from the start."""

    noise: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    drift: float = 0.0
    yaw_drift: float = 0.0

    def start(self, rng: np.random.Generator) -> "OdometryStream":
        ang = rng.uniform(-np.pi, np.pi)
        return OdometryStream(self, rng, self.drift * np.array([np.cos(ang), np.sin(ang)]), self.yaw_drift * rng.choice([-1.0, 1.0]))


@dataclasses.dataclass
class OdometryStream:
    """One episode's odometry: its random stream and drift direction."""

    spec: Odometry
    rng: np.random.Generator
    drift_xy: np.ndarray
    drift_yaw: float

    def measure(self, x: np.ndarray, t: float) -> np.ndarray:
        y = x + self.rng.normal(0.0, 1.0, 4) * np.asarray(self.spec.noise)
        y[:2] += self.drift_xy * t
        y[3] = _wrap(y[3] + self.drift_yaw * t)
        return y


SCAN_HZ = 10.0
# a return's disk: 3 sigma of the range noise and what a walker covers
# between scans (0.4 m/s x 0.1 s)
SCAN_RHO = 0.08
# a return this close to an obstacle cell is the map's (3 sigma of the
# range noise and 2 cm) [m]
EXPLAINED = 0.05


# the walkers' speeds are drawn from this range [m/s]
WALKER_SPEED = (0.2, 0.4)


@dataclasses.dataclass
class Walker:
    """A person walking from ``a`` to ``b`` and back at ``speed``."""

    a: np.ndarray
    b: np.ndarray
    speed: float

    def at(self, t: float) -> np.ndarray:
        length = float(np.linalg.norm(self.b - self.a))
        s = (self.speed * t) % (2 * length)
        s = s if s <= length else 2 * length - s
        return self.a + (self.b - self.a) * (s / length)


def _walker(mf: MapFilter, rng: np.random.Generator, robot: np.ndarray) -> Walker:
    """A straight path of 1.5-4 m through free space (0.3 m from every
    obstacle along it) whose start is at least 1 m from the robot."""
    (lo, hi) = mf.world.bounds
    for _ in range(10000):
        a = rng.uniform(lo, hi)
        d = rng.uniform(1.5, 4.0)
        ang = rng.uniform(-np.pi, np.pi)
        b = a + d * np.array([np.cos(ang), np.sin(ang)])
        if np.linalg.norm(a - robot) < 1.0 or np.any(b < lo) or np.any(b > hi):
            continue
        if all(mf.world.clearance(a + s * (b - a)) > 0.3 for s in np.linspace(0.0, 1.0, 40)):
            return Walker(a, b, float(rng.uniform(*WALKER_SPEED)))
    raise RuntimeError("no free path for a walker")


def room(seed: int, tmp) -> tuple[str, np.ndarray]:
    """A generated room written as a map_server map under ``tmp``: the YAML
    path and the MuJoCo boxes."""
    m = maps.generated_room(seed)
    path = maps.save(m, tmp / f"room{seed}.yaml")
    return str(path), maps.boxes(m)
