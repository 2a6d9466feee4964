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
    # what the filter applies when no input meets the condition: "ascent"
    # (the paper's) or "brake" (lbcbf's braking fallback: the robot stops)
    fallback: str = "ascent"

    def stopping_time(self, speed: float = V_MAX) -> float:
        """How long the robot takes to stop from ``speed`` at full
        deceleration, after the command's latency (the delay and one
        period) and a scan period [s]."""
        return speed / A_MAX + self.delay + 1.0 / self.rate_hz + 1.0 / SCAN_HZ

    def walk_margin(self, speed: float = V_MAX) -> float:
        """How far a person walking at ``person_speed`` gets in the
        ``stopping_time`` from ``speed`` [m]: a return grown by it keeps the
        robot where it can stop before that person reaches it, so a person
        in view who walks on into the robot meets it at rest."""
        return self.person_speed * self.stopping_time(speed)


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
            self.model, self.clf, self.mm, gamma=1.0, period=1.0 / t.rate_hz, delay=t.delay, lag=t.lag, slew=t.slew, model_error=me, fallback=t.fallback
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
    looks: bool = True,
) -> Episode:
    """One seeded episode. ``planner``: ``"straight"`` drives at full
    acceleration towards random goals across the map, through whatever
    stands between (with a slow weave); ``"waypoints"`` the same towards
    random free points near the robot; ``"astar"`` follows A* paths on
    the static map (``planner.AStar``) to random reachable goals, steering
    at a point 0.3 m ahead. ``people`` walkers cross the robot's
    path at 0.5-1.4 m/s (``Walker``; ``looks``: whether they halt before
    walking into the robot); with ``scan`` the filter sees them (and everything else)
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
    steps_of = np.random.default_rng([seed, 3])
    walkers = [Walker(mf, steps_of, x0, looks) for _ in range(people)]
    sim = rover.RoverSim(
        obstacles, np.array([x0[0], x0[1], x0[3]]), servo=servo, driver=driver, people=people
    )
    for k, w in enumerate(walkers):
        sim.move_person(k, w.pos)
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
    contact_unseen = False
    dt = sim.model.opt.timestep
    # per walker: since when the LiDAR has seen it without a break, and the
    # robot's speed then (None: not in the last scan)
    seen_since: list = [None] * people

    def each(s):
        nonlocal min_h, contact_t, contact_speed, contact_unseen
        x = s.state()
        for k, w in enumerate(walkers):
            s.move_person(k, w.advance(dt, x))
        if trace is not None:
            trace["t"].append(s.t)
            trace["x"].append(x)
        if contact_t is None and s.contact():
            contact_t, contact_speed = s.t, abs(float(x[2]))
            told = mf.told
            contact_unseen = any(
                seen_since[k] is None or s.t - seen_since[k][0] < told.stopping_time(seen_since[k][1])
                for k in s.people_touching()
            )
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
            for j, w in enumerate(walkers):
                seen = len(hits) > 0 and np.min(np.linalg.norm(hits - w.pos, axis=1)) <= rover.PERSON_RADIUS + 0.05
                seen_since[j] = (seen_since[j] or (sim.t, abs(float(sim.state()[2])))) if seen else None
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
        contact_unseen=contact_unseen,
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
# a return's disk: 3 sigma of the range noise and 5 cm (how far a
# walker gets between scans and while the robot brakes is the walk
# margin's, ``Told.walk_margin``)
SCAN_RHO = 0.08
# a return this close to an obstacle cell is the map's (3 sigma of the
# range noise and 2 cm) [m]
EXPLAINED = 0.05


# the walkers' speeds are drawn from this range, a stroll to a brisk walk [m/s]
WALKER_SPEED = (0.5, 1.4)
# a walker who looks where it walks does not step closer to the robot
# once their disks (the person's and the protected one) are this close [m]
LOOK_GAP = 0.1
# and, halted this long, walks on along a new leg [s]
LOOK_PATIENCE = 1.0
# a walker's legs keep this far from every obstacle cell [m]
WALKER_CLEARANCE = 0.3


class Walker:
    """A person who crosses the robot's path: straight legs at ``speed``,
    each aimed, when it starts, through a point 0.5-2.5 m ahead of the
    robot on its heading, at 30-150 degrees to it, and on for 1-2 m past
    it; no leg passes through the robot where it stands when the leg
    starts, and once started a leg does not follow the robot (a crossing,
    not a chase). Where no crossing leg is free, a leg in a random free
    direction. A walker that ``looks`` does not step closer to the robot
    once the gap between them is under ``LOOK_GAP`` (as people do not walk
    into what stands in front of them) and after ``LOOK_PATIENCE`` walks a
    new leg; one that does not look walks on into it."""

    def __init__(self, mf: MapFilter, rng: np.random.Generator, robot: np.ndarray, looks: bool):
        self.mf = mf
        self.rng = rng
        self.looks = looks
        self.speed = float(rng.uniform(*WALKER_SPEED))
        (lo, hi) = mf.world.bounds
        for _ in range(10000):
            p = rng.uniform(lo, hi)
            if np.linalg.norm(p - robot[:2]) >= 1.5 and mf.world.clearance(p) > WALKER_CLEARANCE:
                self.pos = p
                break
        else:
            raise RuntimeError("no free place for a walker")
        self.goal = self.pos.copy()
        self.halted = 0.0

    def _free(self, a: np.ndarray, b: np.ndarray, robot: np.ndarray) -> bool:
        (lo, hi) = self.mf.world.bounds
        if np.any(b < lo) or np.any(b > hi):
            return False
        d = b - a
        s = np.clip(np.dot(robot[:2] - a, d) / max(np.dot(d, d), 1e-12), 0.0, 1.0)
        if np.linalg.norm(a + s * d - robot[:2]) < rover.PERSON_RADIUS + rover.ROBOT_RADIUS + LOOK_GAP:
            return False
        n = max(2, int(np.linalg.norm(d) / 0.05))
        return all(self.mf.world.clearance(a + t * d) > WALKER_CLEARANCE for t in np.linspace(0.0, 1.0, n))

    def _leg(self, robot: np.ndarray) -> np.ndarray:
        heading = np.array([np.cos(robot[3]), np.sin(robot[3])])
        rng = self.rng
        for _ in range(60):
            c = robot[:2] + rng.uniform(0.5, 2.5) * heading
            d = c - self.pos
            if np.linalg.norm(d) < 0.3:
                continue
            d /= np.linalg.norm(d)
            if abs(d[0] * heading[1] - d[1] * heading[0]) < 0.5:
                continue
            b = c + rng.uniform(1.0, 2.0) * d
            if self._free(self.pos, b, robot):
                return b
        for _ in range(60):
            ang = rng.uniform(-np.pi, np.pi)
            b = self.pos + rng.uniform(1.0, 3.0) * np.array([np.cos(ang), np.sin(ang)])
            if self._free(self.pos, b, robot):
                return b
        return self.pos.copy()

    def advance(self, dt: float, robot: np.ndarray) -> np.ndarray:
        """The walker's place after ``dt`` more seconds, with the robot's
        state ``robot`` now."""
        if self.halted > LOOK_PATIENCE or np.linalg.norm(self.goal - self.pos) < 1e-9:
            self.goal = self._leg(robot)
            self.halted = 0.0
        d = self.goal - self.pos
        dist = float(np.linalg.norm(d))
        if dist < 1e-9:
            self.halted += dt  # no free leg: stand, and look again later
            return self.pos
        nxt = self.pos + d * min(1.0, self.speed * dt / dist)
        if self.looks:
            near = rover.PERSON_RADIUS + rover.ROBOT_RADIUS + LOOK_GAP
            gap = np.linalg.norm(nxt - robot[:2])
            if gap < near and gap < np.linalg.norm(self.pos - robot[:2]):
                self.halted += dt
                return self.pos
        self.pos = nxt
        return self.pos


def room(seed: int, tmp) -> tuple[str, np.ndarray]:
    """A generated room written as a map_server map under ``tmp``: the YAML
    path and the MuJoCo boxes."""
    m = maps.generated_room(seed)
    path = maps.save(m, tmp / f"room{seed}.yaml")
    return str(path), maps.boxes(m)
