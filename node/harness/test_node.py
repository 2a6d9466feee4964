"""An independent client for lbcbf-node: it plays the robot over Zenoh.

The harness talks to the node binary over loopback only (tcp/127.0.0.1,
multicast scouting off). Every message it sends is encoded, and every
message it receives is decoded, by rosbags' CDR serializer for the ROS 2
message types: it is the oracle for the node's encoding. It simulates a
unicycle base that ramps its speed to each received `cmd_vel` over one
period, publishes a map, odometry at 50 Hz, 360-beam scans at 10 Hz (of the
map and of a person who is not on it) and an aggressive `cmd_vel_nav`
straight at them, and checks:

- the robot disk never touches a wall cell or the person (every 5 ms);
- the commands stay inside the limits;
- odometry that goes quiet stops the robot within one period past the
  timeout;
- malformed payloads on every topic neither crash the node nor move the
  robot, and a valid message resumes filtering.

It writes the measured latency (a `cmd_vel_nav` to the next `cmd_vel`) and
the node's CPU use to `target/node-harness.json`.

Run: `cargo build --release --manifest-path node/Cargo.toml && pytest node/harness`.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh
import zenoh.ext
from rosbags.typesys import Stores, get_typestore

ROOT = Path(__file__).resolve().parents[2]
TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types
# Jazzy's Marker (textures and meshes added since Humble): the node writes it
JAZZY = get_typestore(Stores.ROS2_JAZZY)
RATE_HZ = 50.0
PERIOD = 1.0 / RATE_HZ
ODOM_TIMEOUT = 0.2
# a stamped command older than this on arrival was not stamped when sent [s]
STAMP_AGE_MAX = 1.0
RADIUS = 0.2
V_MAX, OMEGA_MAX, A_MAX = 0.22, 1.4, 0.18
RES = 0.05
PERSON = (2.4, 1.5, 0.2)  # x, y, radius: not on the map
MOUNT_X = -0.032  # a TurtleBot3 Burger's scanner behind the base's centre


def transform(parent: str, child: str, x: float, y: float, th: float):
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(time.time(), parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2)),
        ),
    )


def tf_msg(*transforms) -> bytes:
    return ser(T["tf2_msgs/msg/TFMessage"](transforms=list(transforms)), "tf2_msgs/msg/TFMessage")


def cmd_msg(v: float, w: float, stamped: bool) -> bytes:
    if not stamped:
        return ser(twist(v, w), "geometry_msgs/msg/Twist")
    st = T["geometry_msgs/msg/TwistStamped"](header=header(time.time(), "base_link"), twist=twist(v, w))
    return ser(st, "geometry_msgs/msg/TwistStamped")


def ser(msg, typename: str) -> bytes:
    return bytes(TS.serialize_cdr(msg, typename))


def de(payload: bytes, typename: str):
    return TS.deserialize_cdr(payload, typename)


def stamp(t: float):
    return T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int((t % 1.0) * 1e9))


def header(t: float, frame: str):
    return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id=frame)


def room(w: int = 80, h: int = 60) -> np.ndarray:
    """A 4 m x 3 m room at 0.05 m with one-cell walls (row-major from y=0)."""
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


def map_msg(occ: np.ndarray) -> bytes:
    h, w = occ.shape
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=stamp(0.0), resolution=RES, width=w, height=h, origin=pose
    )
    data = np.where(occ, 100, 0).astype(np.int8).ravel()
    return ser(T["nav_msgs/msg/OccupancyGrid"](header=header(0.0, "map"), info=info, data=data), "nav_msgs/msg/OccupancyGrid")


def twist(v: float, w: float):
    V = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/Twist"](linear=V(x=v, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=w))


def odom_msg(t: float, x: float, y: float, th: float, v: float, w: float, frame: str = "map") -> bytes:
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2)),
    )
    msg = T["nav_msgs/msg/Odometry"](
        header=header(t, frame),
        child_frame_id="base_footprint" if frame == "odom" else "base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist(v, w), covariance=np.zeros(36)),
    )
    return ser(msg, "nav_msgs/msg/Odometry")


def clearance(occ: np.ndarray, x: float, y: float) -> float:
    """Distance from (x, y) to the nearest occupied cell square, and to the person."""
    h, w = occ.shape
    j, i = np.nonzero(occ)
    dx = np.maximum(np.maximum(i * RES - x, x - (i + 1) * RES), 0.0)
    dy = np.maximum(np.maximum(j * RES - y, y - (j + 1) * RES), 0.0)
    walls = float(np.min(np.hypot(dx, dy)))
    px, py, pr = PERSON
    return min(walls, math.hypot(x - px, y - py) - pr)


def scan_msg(t: float, occ: np.ndarray, x: float, y: float, th: float) -> bytes:
    """360 beams, ray-marched at 5 mm through the grid, and exact against the person."""
    n, rmax = 360, 3.5
    a = th - math.pi + 2 * math.pi * np.arange(n) / n
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    s = np.arange(0.0, rmax, 0.005)
    pts = np.array([x, y]) + s[None, :, None] * d[:, None, :]
    ij = np.floor(pts / RES).astype(int)
    h, w = occ.shape
    inside = (ij[..., 0] >= 0) & (ij[..., 0] < w) & (ij[..., 1] >= 0) & (ij[..., 1] < h)
    hit = ~inside | occ[np.clip(ij[..., 1], 0, h - 1), np.clip(ij[..., 0], 0, w - 1)]
    first = np.where(hit.any(axis=1), s[np.argmax(hit, axis=1)], np.inf)
    px, py, pr = PERSON
    m = np.array([x - px, y - py])
    b = d @ m
    c = m @ m - pr * pr
    disc = b * b - c
    tp = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    tp = np.where(tp >= 0, tp, np.inf)
    r = np.minimum(first, tp).astype(np.float32)
    r[r > rmax] = np.inf
    msg = T["sensor_msgs/msg/LaserScan"](
        header=header(t, "base_scan"),
        angle_min=float(a[0] - th),
        angle_max=float(a[-1] - th),
        angle_increment=float(2 * math.pi / n),
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.05,
        range_max=rmax,
        ranges=r,
        intensities=np.zeros(0, dtype=np.float32),
    )
    return ser(msg, "sensor_msgs/msg/LaserScan")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ZenohLink:
    """The harness's Zenoh session: a peer connected to one loopback endpoint."""

    # the node's `/diagnostics` reach this link (its key is `<prefix>/diagnostics`)
    diagnostics = True

    def __init__(self, endpoint: str, prefix: str):
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.prefix = prefix
        self.subs = []

    def key(self, topic: str) -> str:
        return f"{self.prefix}/{topic}"

    def subscribe(self, topic: str, on_bytes) -> None:
        self.subs.append(
            self.session.declare_subscriber(self.key(topic), lambda s: on_bytes(bytes(s.payload.to_bytes())))
        )

    def put(self, topic: str, payload: bytes) -> None:
        self.session.put(self.key(topic), payload)

    def close(self) -> None:
        for s in self.subs:
            s.undeclare()
        self.session.close()


# The node's topics and their ROS types (for rmw_zenoh's keys)
ROS_TYPES = {
    "cmd_vel_nav": "geometry_msgs/msg/Twist",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "odom": "nav_msgs/msg/Odometry",
    "map": "nav_msgs/msg/OccupancyGrid",
    "scan": "sensor_msgs/msg/LaserScan",
    "tf": "tf2_msgs/msg/TFMessage",
    "tf_static": "tf2_msgs/msg/TFMessage",
    "lbcbf/status": "diagnostic_msgs/msg/DiagnosticStatus",
}


def dds_name(ros_type: str) -> str:
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


class RmwZenohLink(ZenohLink):
    """The same session speaking rmw_zenoh's keys, built here from its
    design (`<domain>/<namespace>/<topic>/<DDS type>/<type hash>`) with the
    type hashes from rosbags (`hash_rihs01`, Jazzy's and Kilted's message
    definitions), and putting an rmw_zenoh attachment (zenoh-ext
    serialization) on each sample; it records the node's attachments."""

    diagnostics = False

    def __init__(self, endpoint: str, prefix: str, domain: int = 0):
        super().__init__(endpoint, prefix)
        self.domain = domain
        self.seq = 0
        self.attachments: list[tuple[str, int, int, bytes]] = []
        jazzy, kilted = get_typestore(Stores.ROS2_JAZZY), get_typestore(Stores.ROS2_KILTED)
        self.hashes = {}
        for t in set(ROS_TYPES.values()):
            assert jazzy.hash_rihs01(t) == kilted.hash_rihs01(t), t
            self.hashes[t] = jazzy.hash_rihs01(t)

    def key(self, topic: str) -> str:
        t = ROS_TYPES[topic]
        return f"{self.domain}/{self.prefix}/{topic}/{dds_name(t)}/{self.hashes[t]}"

    def subscribe(self, topic: str, on_bytes) -> None:
        def on_sample(s):
            if s.attachment is not None:
                seq, stamp, gid = zenoh.ext.z_deserialize(
                    tuple[zenoh.ext.Int64, zenoh.ext.Int64, bytes], s.attachment)
                self.attachments.append((topic, int(seq), int(stamp), bytes(gid)))
            on_bytes(bytes(s.payload.to_bytes()))
        self.subs.append(self.session.declare_subscriber(self.key(topic), on_sample))

    def put(self, topic: str, payload: bytes) -> None:
        self.seq += 1
        att = zenoh.ext.z_serialize((zenoh.ext.Int64(self.seq), zenoh.ext.Int64(time.time_ns()), bytes(16)))
        self.session.put(self.key(topic), payload, attachment=att)

    def graph(self) -> list[str]:
        """The liveliness tokens under this domain (the ROS graph)."""
        return sorted(str(r.ok.key_expr) for r in self.session.liveliness().get(f"@ros2_lv/{self.domain}/**")
                      if r.ok is not None)


class Robot:
    """The simulated base and its link to the node (Zenoh, or DDS through a bridge)."""

    def __init__(self, link, stock: bool = False):
        self.link = link
        # a stock ROS 2 base: odometry in `odom`, `map -> odom` on /tf, the
        # scanner's mount on /tf_static, TwistStamped in and out
        self.stock = stock
        # /map and /tf_static again now and then, for the tests about
        # something else (a late subscriber on plain Zenoh gets no history)
        self.repeat_latched = True
        self.map_odom = (0.0, 0.0, 0.0)
        self.bad_stamps: list[tuple[str, float]] = []
        self.stamp_ages: list[float] = []  # a TwistStamped's age on arrival [s]
        self.lock = threading.Lock()
        self.x, self.y, self.th, self.v, self.w = 0.8, 1.5, 0.0, 0.0, 0.0
        self.cmd = (0.0, 0.0)
        self.ramp = (0.0, 0.0, 0.0)  # v at the command, the command's v, its time
        self.cmds: list[tuple[float, float, float]] = []  # (t, v, omega)
        self.statuses: list[tuple[float, object]] = []
        self.diagnostics: list[tuple[float, object]] = []
        # the safe set and the markers, with the true pose when they came
        self.grids: list[tuple[float, object, tuple]] = []
        self.markers: list[tuple[float, object]] = []
        link.subscribe("cmd_vel", self._on_cmd)
        link.subscribe("lbcbf/status", self._on_status)
        if getattr(link, "diagnostics", False):
            link.subscribe("diagnostics", self._on_diagnostics)
            link.subscribe("lbcbf/safe_set", self._on_grid)
            link.subscribe("lbcbf/markers", self._on_markers)

    def _on_cmd(self, payload: bytes):
        t = time.monotonic()
        if self.stock:
            st = de(payload, "geometry_msgs/msg/TwistStamped")
            age = time.time() - (st.header.stamp.sec + st.header.stamp.nanosec * 1e-9)
            # stamped when sent, in the base's frame: never ahead of the
            # clock, never the stamp of something old (a zero or a stale
            # input's stamp is seconds to years old); the bound leaves room
            # for a delivery stall of the shared machine (latency is
            # reported in docs/generated/node-dds-chain.md, not asserted)
            if st.header.frame_id != "base_footprint" or not 0.0 <= age < STAMP_AGE_MAX:
                self.bad_stamps.append((st.header.frame_id, age))
            self.stamp_ages.append(age)
            m = st.twist
        else:
            m = de(payload, "geometry_msgs/msg/Twist")
        with self.lock:
            self.cmds.append((t, m.linear.x, m.angular.z))
            self.ramp = (self.v, m.linear.x, t)
            self.cmd = (m.linear.x, m.angular.z)

    def _on_status(self, payload: bytes):
        m = de(payload, "diagnostic_msgs/msg/DiagnosticStatus")
        with self.lock:
            self.statuses.append((time.monotonic(), m))

    def _on_diagnostics(self, payload: bytes):
        m = de(payload, "diagnostic_msgs/msg/DiagnosticArray")
        with self.lock:
            self.diagnostics.append((time.monotonic(), m))

    def _on_grid(self, payload: bytes):
        m = JAZZY.deserialize_cdr(payload, "nav_msgs/msg/OccupancyGrid")
        with self.lock:
            self.grids.append((time.monotonic(), m, (self.x, self.y, self.th)))

    def _on_markers(self, payload: bytes):
        m = JAZZY.deserialize_cdr(payload, "visualization_msgs/msg/MarkerArray")
        with self.lock:
            self.markers.append((time.monotonic(), m))

    def put(self, topic: str, payload: bytes):
        self.link.put(topic, payload)
        if topic == "odom":
            self.last_odom = time.monotonic()
        elif topic == "tf":
            self.last_tf = time.monotonic()

    def advance(self, dt: float):
        """The base: speed ramped linearly to the command over one period."""
        with self.lock:
            v0, v1, t_cmd = self.ramp
            s = min(1.0, (time.monotonic() - t_cmd) / PERIOD)
            v = v0 + (v1 - v0) * s
            w = self.cmd[1]
            self.x += v * math.cos(self.th) * dt
            self.y += v * math.sin(self.th) * dt
            self.th += w * dt
            self.v, self.w = v, w

    def odom(self, t: float) -> bytes:
        with self.lock:
            if not self.stock:
                # stamped by the wall clock (ROS time): the node ages it by its stamp
                return odom_msg(time.time(), self.x, self.y, self.th, self.v, self.w)
            # the true pose seen from `odom`: inverse(map -> odom) then the pose
            ox, oy, oth = self.map_odom
            c, s_ = math.cos(oth), math.sin(oth)
            dx, dy = self.x - ox, self.y - oy
            return odom_msg(time.time(), c * dx + s_ * dy, -s_ * dx + c * dy, self.th - oth, self.v, self.w, "odom")

    def scanner(self) -> tuple[float, float, float]:
        """The scanner's pose in the map (its mount on a stock base)."""
        with self.lock:
            mx = MOUNT_X if self.stock else 0.0
            return self.x + mx * math.cos(self.th), self.y + mx * math.sin(self.th), self.th

    def close(self):
        self.link.close()


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def node_binary() -> str:
    """The node under test: `LBCBF_NODE_BIN`, else the release build."""
    return os.environ.get("LBCBF_NODE_BIN", str(ROOT / "node/target/release/lbcbf-node"))


def node_process(*args: str, seconds: float = 120.0) -> subprocess.Popen:
    """The node at the harness's rate, timeout and radius, for two minutes at most."""
    return subprocess.Popen(
        [node_binary(), "--rate-hz", str(RATE_HZ), "--odom-timeout", str(ODOM_TIMEOUT), "--radius", str(RADIUS),
         "--seconds", str(seconds), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )


def launch(*extra: str, stock: bool = False, link=ZenohLink, seconds: float = 120.0):
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    prefix = f"harness{port}"
    proc = node_process("--listen", endpoint, "--key-prefix", prefix, *extra, seconds=seconds)
    time.sleep(0.3)
    return proc, Robot(link(endpoint, prefix), stock=stock)


def served(*extra: str, stock: bool = False, link=ZenohLink):
    """A fixture's body: the node and the robot, closed and killed after."""
    proc, robot = launch(*extra, stock=stock, link=link)
    yield proc, robot
    robot.close()
    proc.kill()
    proc.wait(timeout=10)


@pytest.fixture()
def node():
    yield from served()


@pytest.fixture()
def stock_node():
    """The node as a stock TurtleBot on Nav2 (Kilted) needs it: TwistStamped."""
    yield from served("--stamped", stock=True)


@pytest.fixture()
def rmw_node():
    """The node in rmw_zenoh's key format."""
    yield from served("--rmw-zenoh", link=RmwZenohLink)


def drive(robot: Robot, occ: np.ndarray, seconds: float, cmd: tuple[float, float], odom: bool = True,
          sent: list | None = None, skip: str = "") -> float:
    """Runs the simulation for `seconds` of wall time; returns the smallest clearance."""
    t0 = time.monotonic()
    k = 0
    worst = math.inf
    planner = None
    if sent is not None:
        # the planner on its own clock: intervals drawn in [T/2, 3T/2], so
        # its phase against the node's ticks is uniform (the latency then
        # measures the node, not a lucky phase)
        rng = np.random.default_rng(1)

        def plan():
            while time.monotonic() - t0 < seconds:
                robot.put("cmd_vel_nav", cmd_msg(*cmd, robot.stock))
                sent.append(time.monotonic())
                time.sleep(PERIOD * rng.uniform(0.5, 1.5))

        planner = threading.Thread(target=plan)
        planner.start()
        skip = "cmd_vel_nav"
    while (now := time.monotonic()) - t0 < seconds:
        if k % 4 == 0:  # 50 Hz
            if odom and skip != "odom":
                robot.put("odom", robot.odom(now))
            if skip != "cmd_vel_nav":
                robot.put("cmd_vel_nav", cmd_msg(*cmd, robot.stock))
        if robot.stock and k % 10 == 0 and skip != "tf":  # 20 Hz, as AMCL
            with robot.lock:
                mo = robot.map_odom
            robot.put("tf", tf_msg(transform("map", "odom", *mo)))
        if robot.stock and robot.repeat_latched and k % 200 == 0:  # no history on plain Zenoh: repeat
            robot.put("tf_static", tf_msg(transform("base_footprint", "base_link", 0.0, 0.0, 0.0),
                                          transform("base_link", "base_scan", MOUNT_X, 0.0, 0.0)))
        if k % 20 == 0 and skip != "scan":  # 10 Hz
            robot.put("scan", scan_msg(time.time(), occ, *robot.scanner()))
        k += 1
        time.sleep(max(0.0, t0 + k * 0.005 - time.monotonic()))
        robot.advance(0.005)
        with robot.lock:
            worst = min(worst, clearance(occ, robot.x, robot.y) - RADIUS)
    if planner is not None:
        planner.join()
    return worst


def latest_status(robot: Robot):
    with robot.lock:
        return robot.statuses[-1][1] if robot.statuses else None


def values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def send_map(robot: Robot, occ: np.ndarray):
    """The map until the node has it."""
    for _ in range(50):
        robot.put("map", map_msg(occ))
        time.sleep(0.1)
        s = latest_status(robot)
        if s is not None and "no map" not in s.message:
            return
    raise AssertionError(f"the node has no map: {s}")


def scenario_drive(proc, robot: Robot, occ: np.ndarray, seconds: float = 12.0) -> dict:
    """An aggressive planner at full speed straight at the person and the
    wall: the robot drives, never touches anything, the commands stay in the
    limits. Returns the measurements (latency: each `cmd_vel_nav` to the
    next `cmd_vel`)."""
    sent: list[float] = []
    cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
    with robot.lock:
        n_cmd0 = len(robot.cmds)
    worst = drive(robot, occ, seconds, (0.5, 0.0), sent=sent)
    cpu = (cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - wall0)
    with robot.lock:
        cmds = robot.cmds[n_cmd0:]
        statuses = [s for t, s in robot.statuses if t >= wall0]
    assert worst > 0.0, f"the robot touched an obstacle: clearance {worst}"
    assert robot.x > 1.4, f"the robot did not drive (x = {robot.x})"
    filtering = [s for s in statuses if values(s).get("state") == "filtering"]
    assert len(filtering) > 0.9 * len(statuses), [s.message for s in statuses if s.level == 2][:5]
    assert any(s.message in ("modified", "fallback") for s in filtering)
    for _, v, w in cmds:
        assert abs(v) <= V_MAX + 1e-9 and abs(w) <= OMEGA_MAX + 1e-9
    h = [float(values(s)["h"]) for s in filtering]
    filter_us = np.array([float(values(s)["filter_us"]) for s in filtering])
    times = np.array([t for t, _, _ in cmds])
    lat = []
    for t in sent:
        later = times[times > t]
        if later.size:
            lat.append(later[0] - t)
    lat = np.array(lat) * 1e3
    assert lat.size > 0.9 * len(sent), (lat.size, len(sent))
    return {
        "rate_hz": RATE_HZ,
        "latency_ms": {"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)), "n": int(lat.size)},
        "cmd_vel_received": len(cmds),
        "filter_us": {"median": float(np.median(filter_us)), "p99": float(np.percentile(filter_us, 99))},
        "node_cpu_percent": 100.0 * cpu,
        "min_clearance_m": worst,
        "min_h": min(h),
        "final_x_m": robot.x,
    }


def scenario_stale_odometry(robot: Robot, occ: np.ndarray) -> float:
    """Odometry goes quiet: a stop within one period past the timeout.
    Returns the time from the last odometry to the first zero command (ms)."""
    drive(robot, occ, 0.5, (0.5, 0.0))
    t_last = robot.last_odom
    drive(robot, occ, 1.0, (0.5, 0.0), odom=False)
    with robot.lock:
        stops = [t for t, s in robot.statuses if t > t_last and "stale" in s.message]
        zero = [t for t, v, w in robot.cmds if t > t_last and v == 0.0 and w == 0.0]
    assert stops and zero, "no stop on stale odometry"
    stale_ms = (zero[0] - t_last) * 1e3
    # the timeout, one period, and the scheduler's jitter on a loaded machine
    assert stale_ms <= (ODOM_TIMEOUT + PERIOD) * 1e3 + 30.0, stale_ms
    return stale_ms


def scenario_malformed(proc, robot: Robot, occ: np.ndarray, good: dict, bad: dict, inject) -> None:
    """Each payload of `bad[topic]`, put by `inject(topic, payload)`, stops
    the robot within one period and says `malformed`; the node lives, and
    `good[topic]` clears the fault. On a latched topic (the map, published
    once) after a good message, a bad one is rejected and said in the
    status (`rejected_map`), the good one kept: no stop. Filtering resumes
    at the end."""
    for topic, payload in good.items():
        for k, b in enumerate(bad[topic]):
            drive(robot, occ, 0.3, (0.1, 0.0))  # filtering again
            t_bad = time.monotonic()
            inject(topic, b)
            if topic == "map":
                drive(robot, occ, 0.15, (0.1, 0.0))
                assert proc.poll() is None, "the node died"
                with robot.lock:
                    recent = [s for t, s in robot.statuses if t > t_bad]
                    after = [(t, v, w) for t, v, w in robot.cmds if t > t_bad + PERIOD + 0.03]
                rejected = [int(values(s).get("rejected_map", 0)) for s in recent]
                assert max(rejected, default=0) >= k + 1, (topic, [s.message for s in recent[-3:]])
                # (no stop says so; the robot may be at rest for another
                # reason, such as a restart the filter refused)
                assert not any("malformed" in s.message for s in recent), (topic, [s.message for s in recent])
                assert after, topic
                continue
            # the other topics stay fresh; the faulted one says nothing more
            drive(robot, occ, 0.15, (0.1, 0.0), skip=topic)
            assert proc.poll() is None, "the node died"
            with robot.lock:
                recent = [s for t, s in robot.statuses if t > t_bad]
                after = [(t, v, w) for t, v, w in robot.cmds if t > t_bad + PERIOD + 0.03]
            assert any("malformed" in s.message for s in recent), (topic, [s.message for s in recent])
            # every command after the fault (one period and jitter on) is a stop
            assert after and all(v == 0.0 and w == 0.0 for _, v, w in after), (topic, after[:3])
            robot.put(topic, payload)
        robot.put(topic, payload)
    # everything fresh: filtering resumes where the robot is. The planner
    # drove it at the wall through every stop above, and a stop at the edge
    # of C can leave it a hair outside (h about -3e-4): within
    # barrier.recovery_depth the restart is filtered back into C, not
    # refused (the map once more, for the map's scenarios)
    robot.put("map", map_msg(occ))
    drive(robot, occ, 0.5, (0.1, 0.0))
    s = latest_status(robot)
    assert values(s)["state"] == "filtering", s.message
    assert proc.poll() is None


def result_path(name: str) -> Path:
    """In `target/`, or in the folder LBCBF_HARNESS_OUT names (docs/generated)."""
    out = Path(os.environ.get("LBCBF_HARNESS_OUT", ROOT / "target")) / name
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def write_result(name: str, result: dict) -> None:
    out = result_path(name)
    out.write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


def test_the_node_keeps_the_robot_clear_and_stops_on_every_fault(node):
    proc, robot = node
    occ = room()
    send_map(robot, occ)
    result = scenario_drive(proc, robot, occ)
    check_view(robot, occ)
    result["stale_odometry_stop_ms"] = scenario_stale_odometry(robot, occ)

    # malformed payloads: each stops the robot and says so; the node lives
    rng = np.random.default_rng(0)
    good = {
        "cmd_vel_nav": ser(twist(0.1, 0.0), "geometry_msgs/msg/Twist"),
        "odom": robot.odom(time.monotonic()),
        "scan": scan_msg(0.0, occ, robot.x, robot.y, robot.th),
        "map": map_msg(occ),
    }
    bad = {
        topic: [
            rng.integers(0, 256, size=int(rng.integers(0, 300)), dtype=np.uint8).tobytes(),
            payload[: len(payload) // 2],
            b"\x00\x00\x00\x00" + payload[4:],  # big-endian encapsulation
            payload + bytes(32),
        ]
        for topic, payload in good.items()
    }
    bad["cmd_vel_nav"].append(ser(twist(float("nan"), 0.0), "geometry_msgs/msg/Twist"))
    scenario_malformed(proc, robot, occ, good, bad, robot.put)

    # `/diagnostics`, decoded by rosbags: about one a second, each one status
    # with the window's worst level, the told timing and the inputs' ages;
    # the stops above are ERROR, the drive's windows are not
    with robot.lock:
        diags = list(robot.diagnostics)
    seconds = diags[-1][0] - diags[0][0]
    assert len(diags) >= 10 and abs(len(diags) - 1 - seconds) <= 2, (len(diags), seconds)
    for _, d in diags:
        assert len(d.status) == 1
        v = {kv.key: kv.value for kv in d.status[0].values}
        assert {"told_delay_s", "told_lag_s", "fallbacks_per_s", "stops", "age_ms_odom", "min_h"} <= v.keys(), v
        assert d.status[0].level in (0, 1, 2)
        assert (d.status[0].level == 2) == (int(v["stops"]) > 0), (d.status[0].message, v["stops"])
    levels = [d.status[0].level for _, d in diags]
    assert 2 in levels and levels.count(2) < len(levels), levels

    write_result("node-harness.json", result)
    lat, fu = result["latency_ms"], result["filter_us"]
    rows = [
        ("latency, a `cmd_vel_nav` to the next `cmd_vel` (median / p99)",
         f"{lat['median']:.2f} ms / {lat['p99']:.1f} ms (the wait for the next tick is uniform in `[0, T]`, `T` = {PERIOD * 1e3:.0f} ms)"),
        ("filter time per tick (median / p99)",
         f"{fu['median']:.0f} µs / {fu['p99'] / 1e3:.2f} ms (p99: the ticks with a 360-beam scan update)"),
        ("node CPU use", f"{result['node_cpu_percent']:.1f} % of one core"),
        ("odometry goes quiet: first zero `cmd_vel` after the last odometry",
         f"{result['stale_odometry_stop_ms']:.1f} ms (timeout {ODOM_TIMEOUT * 1e3:.0f} ms, period {PERIOD * 1e3:.0f} ms)"),
        ("smallest clearance of the robot disk, checked every 5 ms", f"{result['min_clearance_m']:.3f} m"),
        ("smallest `h` reported", f"{result['min_h']:.1e}"),
    ]
    md = ["| quantity | value |", "|---|---|", *[f"| {a} | {b} |" for a, b in rows], "",
          f"Written by `pytest node/harness/test_node.py` at {RATE_HZ:.0f} Hz.", ""]
    result_path("node-harness.md").write_text("\n".join(md))


def check_view(robot: Robot, occ: np.ndarray) -> None:
    """The safe set and the markers, decoded by rosbags (Jazzy's
    definitions): about one of each a second while the node filtered, the
    grid 4 m at 0.1 m about the robot with every cell 0 (in C) or 100, the
    robot's own cell in C, the markers the level set (49 points), the
    braking point and two commands. The drive's view two seconds in (the
    robot at speed) is drawn into `node-harness-view.png` (docs/ros2.md's
    picture)."""
    from view_png import render

    with robot.lock:
        grids, markers = list(robot.grids), list(robot.markers)
    assert len(grids) >= 5 and len(markers) >= 5, (len(grids), len(markers))
    for _, g, (x, y, _) in grids:
        assert (g.info.width, g.info.height, g.header.frame_id) == (40, 40, "map")
        assert abs(g.info.resolution - 0.1) < 1e-6
        data = np.asarray(g.data)
        assert set(np.unique(data)) <= {0, 100}, np.unique(data)
        # the robot is in C; its cell's centre may be just outside C at
        # the edge the planner drives it to: a free cell next to it
        i = int((x - g.info.origin.position.x) / g.info.resolution)
        j = int((y - g.info.origin.position.y) / g.info.resolution)
        near = data.reshape(40, 40)[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2]
        assert 1 <= i < 39 and 1 <= j < 39 and (near == 0).any(), (x, y, i, j)
    for _, m in markers:
        assert [k.ns for k in m.markers] == ["lbcbf_level_set", "lbcbf_braking_point", "lbcbf_command", "lbcbf_command"]
        assert [k.type for k in m.markers] == [4, 2, 0, 0]
        assert len(m.markers[0].points) in (0, 49)
    # two seconds into the drive, and the markers sent with it
    t, g, pose = min(grids, key=lambda v: abs(v[0] - grids[0][0] - 2.0))
    m = min(markers, key=lambda v: abs(v[0] - t))[1]
    render(result_path("node-harness-view.png"), occ, RES, g, m, pose, PERSON)


def scenario_stock(proc, robot: Robot) -> dict:
    """Odometry in `odom`, `map -> odom` on /tf at 20 Hz, the scanner 32 mm
    behind the centre on /tf_static, TwistStamped in and out (rosbags
    encodes and decodes all of it): the node filters, relocalises, and stops
    when TF goes quiet. Returns the age of the node's stamped commands on
    arrival (its clock and the harness's are the machine's): the wire's
    one-way latency from the node to the base."""
    occ = room()
    robot.map_odom = (0.3, -0.2, 0.1)
    send_map(robot, occ)
    wall0 = time.monotonic()
    worst = drive(robot, occ, 5.0, (0.5, 0.0))
    # AMCL corrects the drift: map -> odom steps by 0.1 m, the true pose does not
    with robot.lock:
        robot.map_odom = (0.4, -0.2, 0.1)
    worst = min(worst, drive(robot, occ, 3.0, (0.5, 0.0)))
    with robot.lock:
        statuses = [s for t, s in robot.statuses if t >= wall0]
        bad = list(robot.bad_stamps)
    assert worst > 0.0, f"the robot touched an obstacle: clearance {worst}"
    assert robot.x > 1.4, f"the robot did not drive (x = {robot.x})"
    filtering = [s for s in statuses if values(s).get("state") == "filtering"]
    assert len(filtering) > 0.9 * len(statuses), [s.message for s in statuses if s.level == 2][:5]
    assert any(s.message in ("modified", "fallback") for s in filtering)
    assert int(values(statuses[-1])["relocalisations"]) >= 1, values(statuses[-1])
    assert not bad, bad[:3]
    # TF goes quiet: a stop once map -> odom is older than tf.timeout (0.5 s)
    drive(robot, occ, 1.2, (0.1, 0.0), skip="tf")
    t_quiet = robot.last_tf  # the last map -> odom sent
    with robot.lock:
        stops = [t for t, s in robot.statuses if t > t_quiet and "transform" in s.message]
        late = [(t, v, w) for t, v, w in robot.cmds if t > t_quiet + 0.5 + PERIOD + 0.05]
    assert stops, "no stop when TF went quiet"
    # not before the timeout; within one period (and jitter) after it
    assert 0.5 - 0.01 <= stops[0] - t_quiet <= 0.5 + PERIOD + 0.05, stops[0] - t_quiet
    assert late and all(v == 0.0 and w == 0.0 for _, v, w in late), late[:3]
    # TF again: filtering resumes
    drive(robot, occ, 0.5, (0.1, 0.0))
    s = latest_status(robot)
    assert values(s)["state"] == "filtering", s.message
    assert proc.poll() is None
    with robot.lock:
        ages = np.array(robot.stamp_ages) * 1e3
    return {"median": float(np.median(ages)), "p99": float(np.percentile(ages, 99)), "n": int(ages.size)}


def test_a_stock_turtlebot_odometry_in_odom_tf_and_twist_stamped(stock_node):
    scenario_stock(*stock_node)


def test_the_node_in_rmw_zenohs_format_drives_stops_and_is_in_the_graph(rmw_node):
    """Keys, type hashes and attachments built independently (rosbags'
    hashes, zenoh-ext's Python serializer): the drive and the stale-odometry
    stop as above, the node's tokens in the ROS graph, an attachment with
    rising sequence numbers on every command."""
    proc, robot = rmw_node
    link = robot.link
    occ = room()
    send_map(robot, occ)
    result = scenario_drive(proc, robot, occ, seconds=4.0)
    scenario_stale_odometry(robot, occ)
    graph = link.graph()
    node = [k for k in graph if "/NN/" in k]
    assert len(node) == 1 and node[0].endswith(f"/%/%{link.prefix}/lbcbf_safety_filter"), graph
    zid = node[0].split("/")[2]
    for topic, kind in [("cmd_vel_nav", "MS"), ("odom", "MS"), ("map", "MS"), ("scan", "MS"),
                        ("cmd_vel", "MP"), ("lbcbf/status", "MP")]:
        t = ROS_TYPES[topic]
        mangled = f"/{link.prefix}/{topic}".replace("/", "%")
        want = f"/{zid}/0/"
        hits = [k for k in graph if want in k and f"/{kind}/" in k
                and f"/{mangled}/{dds_name(t)}/{link.hashes[t]}/" in k]
        assert len(hits) == 1, (topic, graph)
    cmds = [a for a in link.attachments if a[0] == "cmd_vel"]
    assert len(cmds) > 100
    seqs = [a[1] for a in cmds]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert len({a[3] for a in cmds}) == 1 and len(cmds[0][3]) == 16
    ages = [time.time_ns() - a[2] for a in cmds]
    assert all(0 <= a < 60e9 for a in ages)
    assert result["min_clearance_m"] > 0.0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_ends_the_run_with_a_zero_command_and_a_stop(sig):
    """Driving at 0.1 m/s, SIGINT or SIGTERM: the node's last command is a
    zero, its last status a stop that says it is ending, and it exits 0."""
    proc, robot = launch()
    try:
        occ = room()
        send_map(robot, occ)
        drive(robot, occ, 2.0, (0.1, 0.0))
        with robot.lock:
            assert any(v > 0.0 for _, v, _ in robot.cmds[-20:]), "the robot was not driving"
        t_sig = time.monotonic()
        proc.send_signal(sig)
        # the base keeps its inputs coming while the node ends
        deadline = time.monotonic() + 10.0
        while proc.poll() is None and time.monotonic() < deadline:
            drive(robot, occ, 0.1, (0.1, 0.0))
        assert proc.wait(timeout=10) == 0, proc.stderr.read().decode()
        time.sleep(0.3)  # the last samples' delivery
        with robot.lock:
            after = [(v, w) for t, v, w in robot.cmds if t > t_sig]
            ends = [s for t, s in robot.statuses if t > t_sig and "ending" in s.message]
        assert after and after[-1] == (0.0, 0.0), after[-3:]
        assert ends and ends[-1].level == 2, [s.message for s in ends]
    finally:
        robot.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
