"""A TurtleBot3 Burger-sized differential drive in MuJoCo: its MJCF, the
base driver that turns ``(v, omega)`` setpoints into wheel speeds after a
command delay, its odometry, a 2-D LiDAR from MuJoCo's rays, and the
ground truth (contacts, clearance).

Dimensions of the Burger: wheel radius 0.033 m, track 0.160 m, about 1 kg.
The wheels are hinges driven by torque motors under a velocity servo
(proportional-integral on the wheel speed, as a Dynamixel's velocity
mode, clipped to the motor's torque limit, with anti-windup);
the battery sits low behind the axle, so the body rests on a
frictionless rear ball caster (a front one, 3 mm off the floor, catches
it if it pitches forward); wheel-floor contact has
Coulomb friction, so the wheels can slip."""

from __future__ import annotations

import collections
import dataclasses

import mujoco
import numpy as np

WHEEL_RADIUS = 0.033
TRACK = 0.160
# the chassis: a 0.09 m cylinder around the wheel axle; with the wheels'
# outer faces (0.089 m out, 0.033 m ahead) every robot geom lies within
# ROBOT_EXTENT of the axle's centre
CHASSIS_RADIUS = 0.09
ROBOT_EXTENT = float(np.hypot(TRACK / 2 + 0.009, WHEEL_RADIUS))
# the disk the filter protects: the extent and 1 cm
ROBOT_RADIUS = 0.105
# a person: a cylinder of this radius [m]
PERSON_RADIUS = 0.2


@dataclasses.dataclass
class Servo:
    """The wheel servo: proportional gain [N m s/rad], integral time [s]
    and torque limit [N m]. The default gives a velocity loop of about
    20 ms time constant on the loaded wheel and a torque limit that allows
    about 10x the model's acceleration."""

    kp: float = 0.03
    ti: float = 0.05
    torque: float = 0.06


@dataclasses.dataclass
class Driver:
    """The base driver: a setpoint ``(v, omega)`` takes effect ``delay``
    seconds after it is sent; ``ramp`` [s] > 0 moves the wheel setpoints
    linearly from the previous setpoint to the new one over that time (a
    velocity profile, as firmware does), ``0`` jumps."""

    delay: float = 0.02
    ramp: float = 0.02


def _mjcf(obstacles: np.ndarray, servo: Servo, people: int, start: np.ndarray) -> str:
    x, y, yaw = start
    geoms = "\n".join(
        f'    <geom name="obs{k}" type="box" pos="{cx:.6f} {cy:.6f} 0.25" size="{hx:.6f} {hy:.6f} 0.25" '
        'contype="2" conaffinity="2" group="0" rgba="0.45 0.45 0.5 1"/>'
        for k, (cx, cy, hx, hy) in enumerate(obstacles)
    )
    walkers = "\n".join(
        f'    <body name="person{k}" mocap="true" pos="0 0 -5"><geom name="person{k}" type="cylinder" '
        f'size="{PERSON_RADIUS} 0.85" pos="0 0 0.85" contype="2" conaffinity="2" group="2" rgba="0.8 0.5 0.3 1"/></body>'
        for k in range(people)
    )
    r = WHEEL_RADIUS
    return f"""
<mujoco model="lbcbf-rover">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <default><geom friction="1.0 0.005 0.0001"/></default>
  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1" group="3" rgba="0.9 0.9 0.9 1"/>
{geoms}
{walkers}
    <body name="base" pos="{x:.6f} {y:.6f} {r}" euler="0 0 {yaw:.6f}">
      <freejoint name="base"/>
      <geom name="chassis" type="cylinder" size="{CHASSIS_RADIUS} 0.07" pos="0 0 0.08" mass="0.4"
            contype="2" conaffinity="2" group="1" rgba="0.2 0.3 0.8 1"/>
      <geom name="battery" type="box" size="0.03 0.05 0.01" pos="-0.05 0 0.02" mass="0.4"
            contype="0" conaffinity="0" group="1"/>
      <geom name="caster" type="sphere" size="0.01" pos="-0.07 0 {0.01 - r}" mass="0.01"
            condim="1" priority="1" contype="1" conaffinity="1" group="1"/>
      <geom name="caster_front" type="sphere" size="0.01" pos="0.07 0 {0.01 - r + 0.003}" mass="0.01"
            condim="1" priority="1" contype="1" conaffinity="1" group="1"/>
      <body name="wheel_l" pos="0 {TRACK / 2} 0">
        <joint name="wheel_l" type="hinge" axis="0 1 0" damping="1e-4"/>
        <geom name="wheel_l" type="cylinder" size="{r} 0.009" euler="1.5708 0 0" mass="0.1"
              contype="3" conaffinity="3" group="1" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="wheel_r" pos="0 {-TRACK / 2} 0">
        <joint name="wheel_r" type="hinge" axis="0 1 0" damping="1e-4"/>
        <geom name="wheel_r" type="cylinder" size="{r} 0.009" euler="1.5708 0 0" mass="0.1"
              contype="3" conaffinity="3" group="1" rgba="0.1 0.1 0.1 1"/>
      </body>
      <site name="lidar" pos="0 0 0.19"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="wheel_l" joint="wheel_l" ctrllimited="true" ctrlrange="{-servo.torque} {servo.torque}"/>
    <motor name="wheel_r" joint="wheel_r" ctrllimited="true" ctrlrange="{-servo.torque} {servo.torque}"/>
  </actuator>
</mujoco>
"""


class RoverSim:
    """The robot in a world of box obstacles (``(k, 4)``: centre, half
    sizes) with ``people`` kinematic walkers (mocap cylinders, 0.2 m)."""

    def __init__(
        self,
        obstacles: np.ndarray,
        start: np.ndarray,
        servo: Servo | None = None,
        driver: Driver | None = None,
        people: int = 0,
    ):
        self.servo = servo or Servo()
        self.driver = driver or Driver()
        self.model = mujoco.MjModel.from_xml_string(_mjcf(obstacles, self.servo, people, start))
        self.data = mujoco.MjData(self.model)
        m = self.model
        # settle on the floor with the wheels held, then start the clock
        while self.data.time < 0.3:
            mujoco.mj_step(m, self.data)
        self.data.qvel[:] = 0.0
        self.data.time = 0.0
        mujoco.mj_forward(m, self.data)
        self.base = m.body("base").id
        self.robot_geoms = np.array([m.geom(n).id for n in ("chassis", "wheel_l", "wheel_r", "caster", "caster_front")])
        self.is_robot = np.zeros(m.ngeom, dtype=bool)
        self.is_robot[self.robot_geoms] = True
        self.is_obstacle = np.zeros(m.ngeom, dtype=bool)
        for k in range(m.ngeom):
            name = m.geom(k).name
            self.is_obstacle[k] = name.startswith("obs") or name.startswith("person")
        self.people = [m.body(f"person{k}").mocapid[0] for k in range(people)]
        self.person_geoms = {m.geom(f"person{k}").id: k for k in range(people)}
        self.lidar = m.site("lidar").id
        self.obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 4)
        # pending setpoints (t_effect, v, omega) and the ramp's state
        self.pending: collections.deque = collections.deque()
        self.prev = np.zeros(2)
        self.target = np.zeros(2)
        self.t_switch = 0.0
        self.integral = np.zeros(2)
        self.wheel_dofs = np.array([m.joint("wheel_l").dofadr[0], m.joint("wheel_r").dofadr[0]])

    @property
    def t(self) -> float:
        return float(self.data.time)

    def send(self, v: float, omega: float) -> None:
        """A setpoint ``(v, omega)`` sent now (in effect after the delay)."""
        self.pending.append((self.t + self.driver.delay, float(v), float(omega)))

    def _setpoint(self) -> np.ndarray:
        t = self.t
        while self.pending and self.pending[0][0] <= t + 1e-9:
            _, v, w = self.pending.popleft()
            self.prev = self._ramped(t)
            self.target = np.array([v, w])
            self.t_switch = t
        return self._ramped(t)

    def _ramped(self, t: float) -> np.ndarray:
        ramp = self.driver.ramp
        if ramp <= 0.0:
            return self.target.copy()
        s = min(max((t - self.t_switch) / ramp, 0.0), 1.0)
        return self.prev + s * (self.target - self.prev)

    def step(self, seconds: float, each=None) -> None:
        """Advances the physics by ``seconds`` (whole physics steps); calls
        ``each(sim)`` after every step."""
        n = max(1, int(round(seconds / self.model.opt.timestep)))
        for _ in range(n):
            v, w = self._setpoint()
            target = np.array([v - w * TRACK / 2, v + w * TRACK / 2]) / WHEEL_RADIUS
            err = target - self.data.qvel[self.wheel_dofs]
            sv = self.servo
            torque = sv.kp * (err + self.integral / sv.ti)
            limited = np.clip(torque, -sv.torque, sv.torque)
            # anti-windup: integrate only while the torque is not limited
            self.integral += np.where(limited == torque, err * self.model.opt.timestep, 0.0)
            self.data.ctrl[:] = limited
            mujoco.mj_step(self.model, self.data)
            if each is not None:
                each(self)

    def move_person(self, k: int, xy: np.ndarray) -> None:
        self.data.mocap_pos[self.people[k]] = (xy[0], xy[1], 0.0)

    def state(self) -> np.ndarray:
        """The filter's rover state ``(x, y, v, theta)`` from the body:
        ``v`` the forward speed, ``theta`` the yaw."""
        q = self.data.qpos
        w, qx, qy, qz = q[3:7]
        yaw = np.arctan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        vel = self.data.qvel[0:3]
        v = vel[0] * np.cos(yaw) + vel[1] * np.sin(yaw)
        return np.array([q[0], q[1], v, yaw])

    def yaw_rate(self) -> float:
        return float(self.data.qvel[5])

    def contact(self) -> bool:
        """Whether any robot geom touches any obstacle or person (the floor
        excluded)."""
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if (self.is_robot[g1] and self.is_obstacle[g2]) or (self.is_robot[g2] and self.is_obstacle[g1]):
                return True
        return False

    def people_touching(self) -> list[int]:
        """The walkers a robot geom touches now."""
        d = self.data
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            for r, o in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if self.is_robot[r] and o in self.person_geoms:
                    out.append(self.person_geoms[o])
        return out

    def clearance(self, candidates: int = 6) -> float:
        """The least distance between a robot geom and an obstacle box
        (``mj_geomDistance`` on the ``candidates`` boxes nearest the axle)."""
        if len(self.obstacles) == 0:
            return np.inf
        p = self.data.xpos[self.base][:2]
        gap = np.maximum(np.abs(p - self.obstacles[:, :2]) - self.obstacles[:, 2:], 0.0)
        near = np.argsort(np.hypot(gap[:, 0], gap[:, 1]))[:candidates]
        best = np.inf
        fromto = np.zeros(6)
        for k in near:
            g = self.model.geom(f"obs{k}").id
            for r in self.robot_geoms[:3]:
                best = min(best, mujoco.mj_geomDistance(self.model, self.data, r, g, 1.0, fromto))
        return best

    def people_clearance(self) -> float:
        """The least distance between a robot geom and a walker."""
        fromto = np.zeros(6)
        best = np.inf
        for k in range(len(self.people)):
            g = self.model.geom(f"person{k}").id
            for r in self.robot_geoms[:3]:
                best = min(best, mujoco.mj_geomDistance(self.model, self.data, r, g, 1.0, fromto))
        return best

    def scan(self, beams: int, max_range: float, noise: float, rng: np.random.Generator) -> np.ndarray:
        """A planar LiDAR scan from the robot's LiDAR site: the world points
        of the returns within ``max_range`` (``(k, 2)``), ranges with
        Gaussian noise of standard deviation ``noise`` [m]."""
        r = self.scan_ranges(beams, max_range, noise, rng)
        hit = np.isfinite(r)
        origin = self.data.site_xpos[self.lidar][:2]
        angles = self.state()[3] + np.linspace(0.0, 2 * np.pi, beams, endpoint=False)
        return origin + r[hit, None] * np.stack([np.cos(angles[hit]), np.sin(angles[hit])], axis=1)

    def scan_ranges(self, beams: int, max_range: float, noise: float, rng: np.random.Generator) -> np.ndarray:
        """The ranges of ``scan`` (beam 0 straight ahead, counter-clockwise;
        ``inf`` for no return), as a LaserScan carries them."""
        d = self.data
        origin = d.site_xpos[self.lidar].copy()
        yaw = self.state()[3]
        angles = yaw + np.linspace(0.0, 2 * np.pi, beams, endpoint=False)
        dirs = np.zeros((beams, 3))
        dirs[:, 0], dirs[:, 1] = np.cos(angles), np.sin(angles)
        dist = np.full(beams, -1.0)
        geomid = np.full(beams, -1, dtype=np.int32)
        # groups 0 (obstacles) and 2 (people); the robot is group 1
        groups = np.array([1, 0, 1, 0, 0, 0], dtype=np.uint8)
        mujoco.mj_multiRay(self.model, d, origin, dirs.ravel(), groups, 1, -1, geomid, dist, None, beams, max_range)
        hit = (dist >= 0.0) & (dist <= max_range)
        r = np.full(beams, np.inf)
        r[hit] = dist[hit] + noise * rng.standard_normal(hit.sum())
        return r
