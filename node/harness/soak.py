"""Soak and flood for lbcbf-node: long hours and hostile rates.

Soak: the node at 50 Hz for `--minutes` with odometry at 50 Hz, 360-beam
scans at 20 Hz and a planner that keeps the robot moving (forward at full
speed, turns, a reverse), in the harness's room with a person. Measured
from outside, as the base sees it: the interval between consecutive
`cmd_vel` (p50, p99, max), missed ticks (intervals longer than 1.5
periods, and commands received against the ticks the duration holds), the
node's resident memory every 5 s (its growth after a one-minute warm-up),
the smallest clearance of the robot disk.

Flood (after the soak, `--flood-seconds`): odometry and planner commands at
10x their rates (500 Hz), scans at 10x (200 Hz), scans of 100,000 beams,
maps of 4,000 x 4,000 cells, and bursts of 2,000 malformed payloads on
every input topic. Measured: the command intervals during the flood, what
the node said (its stop reasons), whether it resumed filtering after, its
memory.

    python node/harness/soak.py --minutes 30 --flood-seconds 60 --out docs/generated/node-soak.json
    LBCBF_NODE_BIN=node/target/debug/lbcbf-node pytest node/harness/test_soak.py   # the short version

Loopback only (tcp/127.0.0.1, multicast scouting off).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import test_node as tn  # noqa: E402  (the harness's robot, messages and node)


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def page_faults(pid: int) -> tuple[int, int]:
    """The process's minor and major page faults so far (/proc/PID/stat)."""
    try:
        # the fields after the command's closing parenthesis; minflt and
        # majflt are the 10th and 12th fields of the line
        rest = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(rest[7]), int(rest[9])
    except (OSError, IndexError, ValueError):
        return 0, 0


def steal_ms() -> float:
    """The time the hypervisor has taken from this machine's CPUs since boot
    (the `steal` column of /proc/stat, summed over the CPUs) [ms]; 0 where
    the kernel does not say."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
        return int(fields[8]) * 1e3 / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def late_under_steal(stamps: list[float], steal: list[tuple[float, float]]) -> dict:
    """The missed ticks (intervals over 1.5 periods between the node's tick
    stamps, on this process's monotonic clock) and how many of them fall in
    a sampling window of `steal` (monotonic time, cumulative steal [ms]) in
    which the hypervisor took at least the tick's lateness from the CPUs."""
    late = [(a, b) for a, b in zip(stamps, stamps[1:]) if (b - a) > 1.5 * tn.PERIOD]
    covered = 0
    for a, b in late:
        before = [v for t, v in steal if t <= a]
        after = [v for t, v in steal if t >= b]
        if before and after and after[0] - before[-1] >= (b - a - tn.PERIOD) * 1e3:
            covered += 1
    total = steal[-1][1] - steal[0][1] if len(steal) > 1 else 0.0
    return {"late": len(late), "late_under_steal": covered, "steal_ms": round(total, 1)}


def faults_after(sampler, t_warm: float) -> dict:
    """The node's minor and major page faults between the first sample at
    or after `t_warm` seconds and the last."""
    pairs = [f for (t, _), f in zip(sampler.samples, sampler.faults) if t >= t_warm]
    if len(pairs) < 2:
        return {"minor": 0, "major": 0}
    return {"minor": pairs[-1][0] - pairs[0][0], "major": pairs[-1][1] - pairs[0][1]}


def on_our_clock(arrivals: list[tuple[float, float]]) -> list[float]:
    """The node's tick stamps (seconds since its start) moved onto this
    process's monotonic clock, from (arrival time, stamp) pairs: the offset
    is the smallest arrival minus stamp (the fastest delivery)."""
    if not arrivals:
        return []
    offset = min(a - t for a, t in arrivals)
    return [t + offset for _, t in arrivals]


def intervals(times: list[float]) -> dict:
    """Consecutive intervals [ms]: p50, p99, max, and how many exceed 1.5
    periods (`late`: for the node's own tick stamps, a missed tick)."""
    d = np.diff(np.array(times)) * 1e3
    if d.size == 0:
        return {"n": 0}
    return {
        "n": int(d.size),
        "p50_ms": float(np.median(d)),
        "p99_ms": float(np.percentile(d, 99)),
        "max_ms": float(d.max()),
        "late": int(np.sum(d > 1.5 * tn.PERIOD * 1e3)),
    }


def node_ticks(statuses) -> dict:
    """The node's own tick times (the `t` of its statuses): its loop's jitter."""
    return intervals([float(tn.values(s)["t"]) for s in statuses])


class Sampler:
    """The node's resident memory and the machine's steal time every
    `every` seconds, on its own thread."""

    def __init__(self, pid: int, every: float = 1.0):
        self.pid, self.every = pid, every
        self.samples: list[tuple[float, int]] = []
        self.steal: list[tuple[float, float]] = []  # (time.monotonic(), cumulative steal ms)
        self.faults: list[tuple[int, int]] = []  # the node's (minor, major) page faults so far
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        t0 = time.monotonic()
        while not self.stop.is_set():
            self.samples.append((time.monotonic() - t0, rss_kib(self.pid)))
            self.steal.append((time.monotonic(), steal_ms()))
            self.faults.append(page_faults(self.pid))
            self.stop.wait(self.every)

    def close(self):
        self.stop.set()
        self.thread.join()


def soak(proc, robot: tn.Robot, occ: np.ndarray, seconds: float) -> dict:
    """The soak phase; returns its measurements."""
    tn.send_map(robot, occ)
    sampler = Sampler(proc.pid)
    t0 = time.monotonic()
    k = 0
    worst = math.inf
    with robot.lock:
        n0 = len(robot.cmds)
    while (now := time.monotonic()) - t0 < seconds:
        phase = (now - t0) % 12.0
        cmd = (0.5, 0.0) if phase < 6.0 else (0.0, 1.2) if phase < 9.0 else (-0.2, -0.6)
        if k % 4 == 0:  # 50 Hz
            robot.put("odom", robot.odom(now))
            robot.put("cmd_vel_nav", tn.cmd_msg(*cmd, False))
        if k % 10 == 0:  # 20 Hz
            robot.put("scan", tn.scan_msg(time.time(), occ, *robot.scanner()))
        if k % 2000 == 0:  # the map again every 10 s (no transient local on plain Zenoh)
            robot.put("map", tn.map_msg(occ))
        k += 1
        time.sleep(max(0.0, t0 + k * 0.005 - time.monotonic()))
        robot.advance(0.005)
        with robot.lock:
            worst = min(worst, tn.clearance(occ, robot.x, robot.y) - tn.RADIUS)
    wall = time.monotonic() - t0
    sampler.close()
    with robot.lock:
        times = [t for t, _, _ in robot.cmds[n0:]]
        statuses = [s for t, s in robot.statuses if t >= t0]
        status_times = [(t, float(tn.values(s)["t"])) for t, s in robot.statuses if t >= t0]
    rss = sampler.samples
    warm = [r for t, r in rss if t >= min(60.0, seconds / 3)]
    stopped = [s.message for s in statuses if s.level == 2]
    return {
        "seconds": round(wall, 1),
        "cmd_vel": intervals(times),
        "node_ticks": node_ticks(statuses),
        "cmd_vel_received": len(times),
        "ticks_expected": int(wall * tn.RATE_HZ),
        "rss_kib": {"first": rss[0][1], "after_warmup": warm[0] if warm else None, "last": rss[-1][1],
                    "max": max(r for _, r in rss)},
        "rss_growth_kib": (rss[-1][1] - warm[0]) if warm else None,
        "min_clearance_m": worst,
        "stops": len(stopped),
        "stop_reasons": sorted(set(stopped))[:10],
        "steal": late_under_steal(on_our_clock(status_times), sampler.steal),
        # after the warm-up, as the memory: faults of the steady state
        "page_faults_after_warmup": faults_after(sampler, min(60.0, seconds / 3)),
    }


def malformed(rng: np.random.Generator) -> bytes:
    return rng.integers(0, 256, size=int(rng.integers(0, 600)), dtype=np.uint8).tobytes()


def big_scan(now: float, beams: int) -> bytes:
    return tn.ser(tn.T["sensor_msgs/msg/LaserScan"](
        header=tn.header(now, "map"), angle_min=-math.pi, angle_max=math.pi,
        angle_increment=2 * math.pi / beams, time_increment=0.0, scan_time=0.05,
        range_min=0.05, range_max=8.0, ranges=np.full(beams, 3.0, dtype=np.float32),
        intensities=np.array([], dtype=np.float32)), "sensor_msgs/msg/LaserScan")


def flood(proc, robot: tn.Robot, occ: np.ndarray, seconds: float) -> dict:
    """The flood phase: 10x rates, oversized scans and maps, malformed
    bursts; then a quiet second at nominal rates. Returns what happened."""
    rng = np.random.default_rng(7)
    sampler = Sampler(proc.pid, every=1.0)
    huge_map = np.zeros((4000, 4000), dtype=np.int8)
    huge_map[0, :] = huge_map[-1, :] = huge_map[:, 0] = huge_map[:, -1] = 100
    huge_map_msg = tn.map_msg(huge_map)
    scan_big = big_scan(time.time(), 100_000)
    t0 = time.monotonic()
    k = 0
    with robot.lock:
        n0 = len(robot.cmds)
    bursts = 0
    while (now := time.monotonic()) - t0 < seconds:
        robot.put("odom", robot.odom(now))  # 500 Hz
        robot.put("cmd_vel_nav", tn.cmd_msg(0.3, 0.2, False))
        if k % 5 == 0:  # 200 Hz
            robot.put("scan", tn.scan_msg(time.time(), occ, *robot.scanner()))
        if k % 500 == 250:  # every second: a huge scan, a huge map, a malformed burst
            robot.put("scan", scan_big)
            robot.put("map", huge_map_msg)
            for topic in ("cmd_vel_nav", "odom", "scan", "map", "tf", "tf_static"):
                for _ in range(2000 // 6):
                    robot.link.put(topic, malformed(rng))
            bursts += 1
        k += 1
        time.sleep(max(0.0, t0 + k * 0.002 - time.monotonic()))
        robot.advance(0.002)
    flood_end = time.monotonic()
    with robot.lock:
        times = [t for t, _, _ in robot.cmds[n0:]]
        during = [s for t, s in robot.statuses if t0 <= t <= flood_end]
        statuses = [s.message for s in during]
    # then nominal inputs again, a valid message on every topic the
    # flood faulted (an empty TFMessage on the TF topics): the node must
    # resume
    for topic in ("tf", "tf_static"):
        robot.put(topic, tn.tf_msg())
    tn.send_map(robot, occ)
    tn.drive(robot, occ, 3.0, (0.2, 0.0))
    sampler.close()
    last = tn.latest_status(robot)
    return {
        "seconds": round(flood_end - t0, 1),
        "puts_per_s": round((k * 2 + k / 5 + bursts * (2 + 2000)) / (flood_end - t0)),
        "bursts": bursts,
        "cmd_vel": intervals(times),
        "node_ticks": node_ticks(during),
        "stop_reasons": sorted({m.split(":")[1].strip().split(" (")[0] if ":" in m else m for m in statuses
                                if m.startswith("stop")})[:12],
        # a latched input (the map) that goes bad after a good one is
        # rejected and said, never a stop: the largest count seen
        "rejected_map": max((int(tn.values(s).get("rejected_map", 0)) for s in during), default=0),
        "resumed": tn.values(last).get("state") == "filtering",
        "last_status": last.message,
        "alive": proc.poll() is None,
        "rss_kib_max": max(r for _, r in sampler.samples),
    }


def run(minutes: float, flood_seconds: float, tick_priority: int | None = None, lock_memory: bool = False) -> dict:
    extra = (("--tick-priority", str(tick_priority)) if tick_priority else ()) + (("--lock-memory",) if lock_memory else ())
    proc, robot = tn.launch(*extra, seconds=minutes * 60.0 + flood_seconds + 120.0)
    try:
        occ = tn.room()
        result = {
            "rate_hz": tn.RATE_HZ,
            "node_binary": os.path.relpath(tn.node_binary(), tn.ROOT),
            "tick_priority": tick_priority,
            "lock_memory": lock_memory,
            "load_average_at_start": os.getloadavg()[0],
            "soak": soak(proc, robot, occ, minutes * 60.0),
        }
        if flood_seconds > 0:
            result["flood"] = flood(proc, robot, occ, flood_seconds)
        result["alive"] = proc.poll() is None
        return result
    finally:
        robot.close()
        proc.kill()
        proc.wait(timeout=10)


def _kinds(reasons: list[str]) -> list[str]:
    """The reasons without their numbers ("stop: `odom` stale: 0.211 s old"
    -> "`odom` stale"), each once."""
    return sorted({x.removeprefix("stop: ").split(":")[0] for x in reasons})


def markdown(r: dict, cmd: str) -> str:
    s, c, n = r["soak"], r["soak"]["cmd_vel"], r["soak"]["node_ticks"]
    rows = [
        ("duration", f"{s['seconds'] / 60:.1f} min at {r['rate_hz']:.0f} Hz (odometry 50 Hz, scans 20 Hz, a moving planner)"),
        ("the node", f"`{r.get('node_binary', '?')}`, tick thread "
         + (f"SCHED_FIFO priority {r['tick_priority']}" if r.get("tick_priority") else "normal scheduling")
         + ("; memory locked (`lock_memory`)" if r.get("lock_memory") else "")
         + (f"; machine load average {r['load_average_at_start']:.1f} at start" if "load_average_at_start" in r else "")),
        ("the node's tick interval p50 / p99 / max (its status stamps)",
         f"{n['p50_ms']:.2f} / {n['p99_ms']:.2f} / {n['max_ms']:.1f} ms"),
        ("missed ticks (a tick interval > 1.5 periods)", f"{n['late']} of {n['n']:,}"
         + (f"; {s['steal']['late_under_steal']} of them in a second in which the hypervisor took at least "
            f"the tick's lateness from the CPUs (steal time {s['steal']['steal_ms'] / 1e3:.1f} s over the soak)"
            if "steal" in s else "")),
        ("`cmd_vel` interval at the base p50 / p99 / max (> 1.5 periods)",
         f"{c['p50_ms']:.2f} / {c['p99_ms']:.2f} / {c['max_ms']:.1f} ms ({c['late']})"),
        ("commands received / ticks in the duration", f"{s['cmd_vel_received']:,} / {s['ticks_expected']:,}"),
        ("resident memory: after warm-up → last (max)",
         f"{s['rss_kib']['after_warmup'] / 1024:.1f} → {s['rss_kib']['last'] / 1024:.1f} MiB "
         f"(growth {s['rss_growth_kib']} KiB; max {s['rss_kib']['max'] / 1024:.1f} MiB)"),
        *([("the node's page faults after warm-up: minor, major",
            f"{s['page_faults_after_warmup']['minor']:,}, {s['page_faults_after_warmup']['major']:,}")]
          if "page_faults_after_warmup" in s else []),
        ("smallest clearance of the robot disk", f"{s['min_clearance_m']:.3f} m"),
        ("stop ticks (reasons)", f"{s['stops']} ({'; '.join(_kinds(s['stop_reasons'])) or 'none'})"),
    ]
    if "flood" in r:
        f, fc = r["flood"], r["flood"]["node_ticks"]
        rows += [
            ("flood: duration, puts per second", f"{f['seconds']:.0f} s, {f['puts_per_s']:,} /s ({f['bursts']} bursts of 2,000 malformed payloads, a 100,000-beam scan and a 4,000 x 4,000 map each)"),
            ("flood: the node's tick interval p50 / p99 / max, missed ticks", f"{fc['p50_ms']:.2f} / {fc['p99_ms']:.2f} / {fc['max_ms']:.1f} ms, {fc['late']} of {fc['n']:,}"),
            ("flood: what the node said", "; ".join(f["stop_reasons"]) or "nothing"),
            ("flood: alive, filtering again after", f"{f['alive']}, {f['resumed']}"),
            ("flood: largest resident memory", f"{f['rss_kib_max'] / 1024:.1f} MiB"),
        ]
    md = ["| quantity | value |", "|---|---|", *[f"| {a} | {b} |" for a, b in rows], "",
          f"Written by `{cmd}` (the node binary: `LBCBF_NODE_BIN`, else the release build).", ""]
    return "\n".join(md)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--flood-seconds", type=float, default=60.0)
    ap.add_argument("--out", type=Path, default=tn.ROOT / "target" / "node-soak.json")
    ap.add_argument("--tick-priority", type=int, default=None, help="the node's tick_priority (SCHED_FIFO, 1-99)")
    ap.add_argument("--lock-memory", action="store_true", help="the node's lock_memory (mlockall)")
    ap.add_argument("--from-json", type=Path, default=None, help="write the tables from this run's JSON instead of running")
    a = ap.parse_args()
    if a.from_json is not None:
        r = json.loads(a.from_json.read_text())
        a.minutes, a.flood_seconds = r["soak"]["seconds"] / 60, r.get("flood", {}).get("seconds", 0)
        a.tick_priority = r.get("tick_priority")
        a.lock_memory = r.get("lock_memory", False)
        return tables(r, a)
    r = run(a.minutes, a.flood_seconds, a.tick_priority, a.lock_memory)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(r, indent=2))
    print(json.dumps(r, indent=2))
    return tables(r, a)


def tables(r: dict, a) -> int:
    """The Markdown beside the JSON."""
    cmd = f"python node/harness/soak.py --minutes {a.minutes:g} --flood-seconds {a.flood_seconds:g} --out {a.out.name}"
    if a.tick_priority:
        cmd += f" --tick-priority {a.tick_priority}"
    if a.lock_memory:
        cmd += " --lock-memory"
    md = markdown(r, cmd)
    a.out.with_suffix(".md").write_text(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
