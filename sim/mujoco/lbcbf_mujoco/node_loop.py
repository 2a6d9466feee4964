"""The node in the MuJoCo loop: ``lbcbf-node`` filters a planner's
``cmd_vel_nav`` for the MuJoCo rover over Zenoh on loopback.

This module plays everything around the node, in real time: the base
driver (``cmd_vel`` in, after its delay), odometry at 50 Hz and 360-beam
LiDAR scans at 10 Hz from MuJoCo, and a planner that drives straight at
whatever stands between the robot and random goals. Messages are
encoded and decoded by rosbags' CDR serializer for the ROS 2 types. The
node loads the same map_server map the MuJoCo world is built from."""

from __future__ import annotations

import dataclasses
import json
import math
import socket
import subprocess
import threading
import time

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_typestore

import lbcbf

from . import rover, rover_loop

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types


def _ser(msg, name):
    return bytes(TS.serialize_cdr(msg, name))


def _stamp(t):
    return T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int((t % 1.0) * 1e9))


def _header(t, frame):
    return T["std_msgs/msg/Header"](stamp=_stamp(t), frame_id=frame)


def _twist(v, w):
    V = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/Twist"](linear=V(x=v, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=w))


def odom_msg(t, x, y, th, v, w) -> bytes:
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2)),
    )
    return _ser(
        T["nav_msgs/msg/Odometry"](
            header=_header(t, "map"),
            child_frame_id="base_footprint",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=_twist(v, w), covariance=np.zeros(36)),
        ),
        "nav_msgs/msg/Odometry",
    )


def scan_msg(t, sim: rover.RoverSim, rng, beams=360, max_range=3.5, noise=0.01) -> bytes:
    """A LaserScan of MuJoCo's rays, beam 0 straight ahead."""
    hits_dist = sim.scan_ranges(beams, max_range, noise, rng)
    r = hits_dist.astype(np.float32)
    return _ser(
        T["sensor_msgs/msg/LaserScan"](
            header=_header(t, "base_scan"),
            angle_min=0.0,
            angle_max=float(2 * math.pi * (beams - 1) / beams),
            angle_increment=float(2 * math.pi / beams),
            time_increment=0.0,
            scan_time=0.1,
            range_min=0.05,
            range_max=max_range,
            ranges=r,
            intensities=np.zeros(0, dtype=np.float32),
        ),
        "sensor_msgs/msg/LaserScan",
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclasses.dataclass
class NodeEpisode:
    seed: int
    contact_time: float | None
    min_clearance: float
    min_h: float
    goals: int
    cmd_vel: int
    seconds: float
    # status messages of level 2 (stops) and their distinct reasons
    stops: int = 0
    stop_reasons: tuple = ()
    max_speed: float = 0.0


def node_args(ident: dict) -> list[str]:
    """The node told the identified rover (``identified.json``)."""
    r = ident["rover"]
    bound = ",".join(f"{v:.6g}" for v in r["residual"]["bound"])
    return [
        "--rate-hz", "50",
        "--delay", f"{r['told']['delay']:.6g}",
        "--lag", f"{r['told']['lag']:.6g}",
        "--slew", f"{r['slew']:.6g}",
        f"--model-error={bound}",
        "--radius", f"{rover.ROBOT_RADIUS}",
    ]


def run(binary: str, yaml_path: str, boxes: np.ndarray, seed: int, ident: dict, seconds: float = 15.0) -> NodeEpisode:
    """One episode in real time: the node as a subprocess listening on
    ``tcp/127.0.0.1``, this process its only peer (multicast off)."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    prefix = f"mujoco{port}"
    proc = subprocess.Popen(
        [binary, "--listen", endpoint, "--key-prefix", prefix, "--map", yaml_path,
         "--seconds", str(seconds + 5.0), *node_args(ident)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    try:
        return _episode(endpoint, prefix, yaml_path, boxes, seed, seconds, proc)
    finally:
        proc.kill()
        proc.wait(timeout=10)


def _episode(endpoint, prefix, yaml_path, boxes, seed, seconds, proc):
    mf = rover_loop.MapFilter(yaml_path, rover_loop.Told())
    rng = np.random.default_rng(seed)
    x0 = rover_loop.random_start(mf, rng, margin=0.05)
    sim = rover.RoverSim(boxes, np.array([x0[0], x0[1], x0[3]]))
    lock = threading.Lock()
    received = []
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    time.sleep(0.3)
    session = zenoh.open(conf)

    def on_cmd(sample):
        m = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), "geometry_msgs/msg/Twist")
        with lock:
            sim.send(m.linear.x, m.angular.z)
            received.append(sim.t)

    stops: list[str] = []

    def on_status(sample):
        m = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), "diagnostic_msgs/msg/DiagnosticStatus")
        if m.level == 2:
            with lock:
                stops.append(m.message)

    sub = session.declare_subscriber(f"{prefix}/cmd_vel", on_cmd)
    status_sub = session.declare_subscriber(f"{prefix}/lbcbf/status", on_status)
    max_speed = 0.0
    (lo, hi) = mf.world.bounds
    goal = rng.uniform(lo, hi)
    goals = 0
    min_h = np.inf
    contact_t = None
    min_clear = sim.clearance()
    weave = rng.uniform(0.3, 0.9)
    t0 = time.monotonic()
    k = 0
    dt = sim.model.opt.timestep
    try:
        while (now := time.monotonic() - t0) < seconds:
            with lock:
                # physics catches up with the wall clock
                while sim.t < now:
                    sim.step(dt)
                    x = sim.state()
                    max_speed = max(max_speed, abs(float(x[2])))
                    min_h = min(min_h, mf.mm.h_max(x)[0])
                    if contact_t is None and sim.contact():
                        contact_t = sim.t
                x = sim.state()
                w = sim.yaw_rate()
            if k % 10 == 0:  # 50 Hz: odometry and the planner
                session.put(f"{prefix}/odom", odom_msg(time.time(), x[0], x[1], x[3], x[2], w))
                if np.linalg.norm(goal - x[:2]) < 0.25:
                    goals += 1
                    goal = rng.uniform(lo, hi)
                bearing = math.atan2(goal[1] - x[1], goal[0] - x[0])
                err = (bearing - x[3] + math.pi) % (2 * math.pi) - math.pi
                omega = float(np.clip(2.0 * err + 0.8 * math.sin(weave * now), -rover_loop.OMEGA_MAX, rover_loop.OMEGA_MAX))
                session.put(f"{prefix}/cmd_vel_nav", _ser(_twist(rover_loop.V_MAX, omega), "geometry_msgs/msg/Twist"))
            if k % 50 == 0:  # 10 Hz
                with lock:
                    payload = scan_msg(time.time(), sim, rng)
                session.put(f"{prefix}/scan", payload)
                with lock:
                    min_clear = min(min_clear, sim.clearance())
            k += 1
            time.sleep(max(0.0, k * 0.002 - (time.monotonic() - t0)))
            if proc.poll() is not None:
                raise RuntimeError(f"lbcbf-node exited: {proc.stderr.read().decode()[-2000:]}")
    finally:
        sub.undeclare()
        status_sub.undeclare()
        session.close()
    return NodeEpisode(
        seed, contact_t, float(min_clear), float(min_h), goals, len(received), sim.t,
        stops=len(stops), stop_reasons=tuple(sorted(set(stops))), max_speed=max_speed,
    )
