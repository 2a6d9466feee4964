"""The safety filter around a gym-style step loop (no gymnasium needed).

A TurtleBot-like rover in a 4 m x 4 m room with two posts. The "policy"
follows waypoints whose last segment grazes a post: on its own it crashes.
The filter sits between the policy's action and the environment, at the
controller's 50 Hz with the sampled-data guarantee on: the rover never
collides. It does not reach the goal either: where the policy keeps
steering into the post, the filter brakes and the rover waits in front of
it (a safety filter guarantees safety, not progress; going around is the
planner's job). Run:

    python python/examples/safety_filter_loop.py
"""

import json

import numpy as np

import lbcbf

RATE = 50.0  # controller rate [Hz]


class RoverEnv:
    """A minimal gym-style environment: reset() -> obs, step(a) -> (obs, reward, done, info)."""

    def __init__(self, world, goal, dt=1 / RATE, substeps=10):
        self.world, self.goal, self.dt, self.substeps = world, np.asarray(goal), dt, substeps

    def reset(self):
        self.t, self.x = 0.0, np.array([0.4, 0.5, 0.0, 0.0])
        return self.x.copy()

    def step(self, action):
        h = self.dt / self.substeps
        for _ in range(self.substeps):  # RK4 with the action held (zero-order hold)
            f = lambda x: np.array([x[2] * np.cos(x[3]), x[2] * np.sin(x[3]), action[0], action[1]])  # noqa: E731
            k1 = f(self.x)
            k2 = f(self.x + h / 2 * k1)
            k3 = f(self.x + h / 2 * k2)
            k4 = f(self.x + h * k3)
            self.x = self.x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.t += self.dt
        dist = np.linalg.norm(self.x[:2] - self.goal)
        crashed = self.world.in_collision(self.x[:2])
        return self.x.copy(), -dist, dist < 0.15 or crashed, {"crashed": crashed}


class WaypointPolicy:
    """Cruise through waypoints whose straight segments graze the posts: on
    its own it collides."""

    def __init__(self, waypoints, a_m, omega_m, cruise=0.22):
        self.waypoints, self.a_m, self.omega_m, self.cruise, self.i = np.asarray(waypoints), a_m, omega_m, cruise, 0

    def __call__(self, x):
        if self.i + 1 < len(self.waypoints) and np.linalg.norm(self.waypoints[self.i] - x[:2]) < 0.2:
            self.i += 1
        target = self.waypoints[self.i]
        heading = np.arctan2(target[1] - x[1], target[0] - x[0])
        turn = np.angle(np.exp(1j * (heading - x[3])))
        speed = min(self.cruise, 0.5 * np.linalg.norm(self.waypoints[-1] - x[:2]))
        return np.array([np.clip(2 * (speed - x[2]), -self.a_m, self.a_m), np.clip(3 * turn, -self.omega_m, self.omega_m)])


def main():
    posts = [{"shape": {"type": "ball", "radius": 0.3}, "center": c} for c in ([1.5, 1.3], [2.7, 2.6])]
    world = lbcbf.World.from_json(
        json.dumps({"bounds_min": [0, 0], "bounds_max": [4, 4], "obstacles": posts, "robot_radius": 0.2})
    )
    goal = np.array([3.5, 3.5])
    model = lbcbf.Rover.hardware()
    clf = lbcbf.RoverClf(a_m=model.a_m)
    margin = lbcbf.MarginMap(world, clf, b=0.1, spacing=0.05)
    # the filter: in three lines, between the policy and the environment
    safety = lbcbf.SafetyFilter(model, clf, margin, gamma=1.0, period=1 / RATE)
    waypoints = [(2.3, 0.7), (3.0, 2.0), tuple(goal)]
    for filtered in (False, True):
        env, policy = RoverEnv(world, goal), WaypointPolicy(waypoints, model.a_m, model.omega_m)
        safety.reset()
        obs, done, k, modified = env.reset(), False, 0, 0
        while not done and k < int(60 * RATE):
            action = policy(obs)
            if filtered:
                action, info = safety.step(env.t, obs, action)
                modified += info["status"] != "nominal"
            obs, reward, done, env_info = env.step(action)
            k += 1
        outcome = "crashed" if env_info["crashed"] else ("reached the goal" if -reward < 0.15 else "stopped short")
        print(f"{'with' if filtered else 'without'} the filter: {outcome} after {k / RATE:.1f} s"
              + (f" (the filter changed {modified} of {k} actions)" if filtered else ""))
    assert not env_info["crashed"], "the filtered rover must not collide"


if __name__ == "__main__":
    main()
