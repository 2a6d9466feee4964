"""The node on a real ROS 2 wire: DDS peers, zenoh-bridge-ros2dds, the node.

```text
stand-in ROS 2 node (CycloneDDS)  --rt/cmd_vel_nav, rt/odom, rt/scan, rt/map, rt/tf, rt/tf_static-->
  bridge (zenoh-plugin-ros2dds, node/bridge)  --Zenoh, tcp/127.0.0.1-->  lbcbf-node
  lbcbf-node  --cmd_vel, lbcbf/status-->  bridge  --rt/cmd_vel, rt/lbcbf/status-->  stand-in node
```

The stand-in node is a CycloneDDS participant (the PyPI package) with ROS
2's DDS names, types and default QoS per topic, announcing its endpoints on
``ros_discovery_info`` as ROS 2 nodes do (the bridge routes nothing
without it). Everything is on loopback: CycloneDDS bound to 127.0.0.1 with
multicast off and unicast discovery, in a private domain; the bridge's
Zenoh side listens on tcp/127.0.0.1 with scouting off; the node connects to
it. The scenarios are the Zenoh harness's (``test_node.py``): the drive at
full speed into a wall and a person, odometry going quiet, and a stock
TurtleBot (odometry in ``odom``, TF, TwistStamped). The latency the chain
adds is the difference of its median to the direct Zenoh link's, measured
in the same run; both go to ``target/node-dds-chain.json``.

Run: ``cargo build --manifest-path node/bridge/Cargo.toml`` (cmake and
libclang for its CycloneDDS), then ``pytest node/harness``;
``LBCBF_BRIDGE_BIN`` points at another build of the bridge.
"""

import os
import subprocess
import threading
import time

import numpy as np
import pytest

import ros2_dds
import test_node as tn

BRIDGE_READY_S = 20.0


class DdsLink:
    """The harness's side of the wire as a ROS 2 node on DDS."""

    def __init__(self, domain: int, stamped: bool):
        self.dds = ros2_dds.RosParticipant(domain, "lbcbf_harness", stamped=stamped)
        for topic in ("cmd_vel_nav", "odom", "scan", "map", "tf", "tf_static"):
            self.dds.publisher(topic)
        self.dds.announce()

    def subscribe(self, topic: str, on_bytes) -> None:
        self.dds.subscriber(topic, on_bytes)
        self.dds.announce()

    def put(self, topic: str, payload: bytes) -> None:
        self.dds.put(topic, payload)

    def close(self) -> None:
        self.dds.close()


def bridge_binary() -> str:
    default = tn.ROOT / "node/target/debug/lbcbf-test-bridge"
    path = os.environ.get("LBCBF_BRIDGE_BIN", str(default))
    if not os.path.exists(path):
        pytest.fail(f"the test bridge is not built at {path}: cargo build --manifest-path node/bridge/Cargo.toml")
    return path


def start_bridge(port: int, domain: int) -> subprocess.Popen:
    proc = subprocess.Popen(
        [bridge_binary(), f"tcp/127.0.0.1:{port}", str(domain), "150"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros2_dds.loopback_env(domain),
    )
    ready = threading.Event()

    def watch():
        for line in proc.stdout:
            if line.startswith("bridge ready"):
                ready.set()

    threading.Thread(target=watch, daemon=True).start()
    if not ready.wait(BRIDGE_READY_S):
        proc.kill()
        raise AssertionError(f"the bridge did not start: {proc.stderr.read()[-2000:]}")
    return proc


def chain(*node_args: str, stock: bool = False):
    """Bridge, node and stand-in ROS 2 node; yields (node process, robot)."""
    port = tn.free_port()
    domain = 1 + port % 200  # a private DDS domain per chain
    bridge = start_bridge(port, domain)
    node = tn.node_process("--connect", f"tcp/127.0.0.1:{port}", *node_args)
    robot = tn.Robot(DdsLink(domain, stamped=stock), stock=stock)
    # the bridge routes a topic once it has seen the DDS endpoint, its node
    # on ros_discovery_info and (towards DDS) the node's Zenoh publisher
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not robot.statuses:
        time.sleep(0.1)
    try:
        assert robot.statuses, "no lbcbf/status over DDS: the bridge made no route"
        yield node, robot
    finally:
        robot.close()
        for p in (node, bridge):
            p.kill()
            p.wait(timeout=10)


@pytest.fixture()
def dds_node():
    yield from chain()


@pytest.fixture()
def dds_stock_node():
    yield from chain("--stamped", stock=True)


@pytest.fixture()
def zenoh_node():
    proc, robot = tn.launch()
    yield proc, robot
    robot.close()
    proc.kill()
    proc.wait(timeout=10)


RESULT: dict = {}


def test_the_drive_and_the_stale_odometry_stop_over_dds(dds_node):
    proc, robot = dds_node
    occ = tn.room()
    tn.send_map(robot, occ)
    result = tn.scenario_drive(proc, robot, occ)
    result["stale_odometry_stop_ms"] = tn.scenario_stale_odometry(robot, occ)
    assert proc.poll() is None
    RESULT["dds"] = result


def test_damaged_and_nan_payloads_over_dds_stop_the_robot(dds_node):
    """A second DDS peer puts damaged bytes under each input topic's type
    name (the bridge forwards a sample's bytes as they are); the robot's own
    writer puts a NaN twist. Each is a stop that says `malformed`."""
    proc, robot = dds_node
    occ = tn.room()
    tn.send_map(robot, occ)
    damaged = ros2_dds.RosParticipant(robot.link.dds.domain, "lbcbf_damaged", raw=True)
    topics = ("cmd_vel_nav", "odom", "scan", "map")
    for topic in topics:
        damaged.publisher(topic)
    damaged.announce()
    tn.drive(robot, occ, 1.0, (0.1, 0.0))  # discovery: the bridge routes the new writers
    good = {
        "cmd_vel_nav": tn.ser(tn.twist(0.1, 0.0), "geometry_msgs/msg/Twist"),
        "odom": robot.odom(time.monotonic()),
        "scan": tn.scan_msg(0.0, occ, robot.x, robot.y, robot.th),
        "map": tn.map_msg(occ),
    }
    rng = np.random.default_rng(0)
    # the node gets the sequence's length and the bytes: truncated or with trailing bytes
    bad = {topic: [rng.integers(0, 256, size=n, dtype=np.uint8).tobytes() for n in (9, 300)] for topic in topics}
    nan = tn.ser(tn.twist(float("nan"), 0.0), "geometry_msgs/msg/Twist")
    bad["cmd_vel_nav"].append(nan)

    def inject(topic: str, payload: bytes) -> None:
        (robot.put if payload == nan else damaged.put)(topic, payload)

    try:
        tn.scenario_malformed(proc, robot, occ, good, bad, inject)
    finally:
        damaged.close()


def test_a_map_and_tf_static_written_once_before_the_node_starts_over_dds():
    """map_server and robot_state_publisher as on a robot: `/map` and
    `/tf_static` written once, transient local, before the bridge's Zenoh
    side has a subscriber and before the node starts; never again. The
    odometry is in `odom`, placed only by a static `map -> odom` (no
    `/tf`), so the node drives only if both latched messages reached it."""
    port = tn.free_port()
    domain = 1 + port % 200
    bridge = start_bridge(port, domain)
    link = DdsLink(domain, stamped=True)
    occ = tn.room()
    link.put("map", tn.map_msg(occ))
    link.put("tf_static", tn.tf_msg(tn.transform("map", "odom", 0.0, 0.0, 0.0),
                                    tn.transform("base_footprint", "base_link", 0.0, 0.0, 0.0),
                                    tn.transform("base_link", "base_scan", tn.MOUNT_X, 0.0, 0.0)))
    time.sleep(1.0)
    node = tn.node_process("--connect", f"tcp/127.0.0.1:{port}", "--stamped")
    robot = tn.Robot(link, stock=True)
    robot.repeat_latched = False
    try:
        wall0 = time.monotonic()
        worst = tn.drive(robot, occ, 6.0, (0.3, 0.0), skip="tf")
        with robot.lock:
            statuses = [s for t, s in robot.statuses if t >= wall0]
        assert statuses, "no lbcbf/status over DDS: the bridge made no route"
        filtering = [s for s in statuses if tn.values(s).get("state") == "filtering"]
        assert len(filtering) > 0.5 * len(statuses), sorted({s.message for s in statuses})
        assert worst > 0.0 and robot.x > 1.2, (worst, robot.x)
        assert node.poll() is None
    finally:
        robot.close()
        for p in (node, bridge):
            p.kill()
            p.wait(timeout=10)


def test_the_same_drive_over_zenoh_alone_for_the_latency_baseline(zenoh_node):
    proc, robot = zenoh_node
    occ = tn.room()
    tn.send_map(robot, occ)
    RESULT["zenoh"] = tn.scenario_drive(proc, robot, occ)


@pytest.fixture()
def zenoh_stock_node():
    proc, robot = tn.launch("--stamped", stock=True)
    yield proc, robot
    robot.close()
    proc.kill()
    proc.wait(timeout=10)


def test_a_stock_turtlebot_over_dds(dds_stock_node):
    RESULT["dds_wire"] = tn.scenario_stock(*dds_stock_node)


def test_the_same_stock_turtlebot_over_zenoh_alone(zenoh_stock_node):
    RESULT["zenoh_wire"] = tn.scenario_stock(*zenoh_stock_node)


def test_the_chain_adds_little_latency():
    """Writes the comparison; runs after the drives above (file order)."""
    if any(k not in RESULT for k in ("dds", "zenoh", "dds_wire", "zenoh_wire")):
        pytest.fail(f"a drive above failed: nothing to compare ({sorted(RESULT)})")
    dds, zen = RESULT["dds"]["latency_ms"], RESULT["zenoh"]["latency_ms"]
    wire_dds, wire_zen = RESULT["dds_wire"], RESULT["zenoh_wire"]
    out = {
        "chain": "CycloneDDS peer -> zenoh-plugin-ros2dds -> Zenoh tcp/127.0.0.1 -> lbcbf-node -> back",
        "dds": RESULT["dds"],
        "zenoh_direct": RESULT["zenoh"],
        "node_to_base_ms": {"dds": wire_dds, "zenoh_direct": wire_zen},
        "added_ms": {
            "node_to_base_median": wire_dds["median"] - wire_zen["median"],
            "node_to_base_p99": wire_dds["p99"] - wire_zen["p99"],
            "planner_to_command_median": dds["median"] - zen["median"],
        },
    }
    tn.write_result("node-dds-chain.json", out)
    d, z = RESULT["dds"], RESULT["zenoh"]
    rows = [
        ("a `cmd_vel` from the node to the base (its `TwistStamped` stamp's age), median / p99",
         f"{wire_dds['median']:.2f} / {wire_dds['p99']:.2f} ms", f"{wire_zen['median']:.2f} / {wire_zen['p99']:.2f} ms"),
        ("a `cmd_vel_nav` to the next `cmd_vel`, median / p99 (includes the wait for the 20 ms tick)",
         f"{dds['median']:.1f} / {dds['p99']:.1f} ms", f"{zen['median']:.1f} / {zen['p99']:.1f} ms"),
        ("`cmd_vel` received in the 12 s drive", str(d["cmd_vel_received"]), str(z["cmd_vel_received"])),
        ("smallest clearance in the drive, checked every 5 ms", f"{d['min_clearance_m']:.3f} m", f"{z['min_clearance_m']:.3f} m"),
        ("odometry goes quiet: first zero `cmd_vel` after the last odometry",
         f"{d['stale_odometry_stop_ms']:.1f} ms", "(`node-harness.json`)"),
    ]
    md = ["| quantity | over DDS and the bridge | over Zenoh alone |", "|---|---|---|"]
    md += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    md.append(
        f"\nThe chain adds {out['added_ms']['node_to_base_median']:.2f} ms (median) to a command's way from the node "
        "to the base. Written by `pytest node/harness/test_dds_chain.py` on the node's test build, 50 Hz.\n"
    )
    tn.result_path("node-dds-chain.md").write_text("\n".join(md))
    # a command still reaches the base within a few ms of the wire
    assert wire_dds["median"] <= 5.0, wire_dds
    assert dds["median"] <= tn.PERIOD * 1e3 + 15.0, dds
