"""Shared fixtures: small worlds built here (no files), the paper's models."""

import json

import numpy as np
import pytest

import lbcbf


def world_json(bounds, obstacles, robot_radius):
    """The crates' JSON world format from (kind, centre, size) tuples."""
    obs = []
    for kind, centre, size in obstacles:
        if kind == "ball":
            shape = {"type": "ball", "radius": size}
        else:
            shape = {"type": "cuboid", "half_extents": [size / 2, size / 2]}
        obs.append({"shape": shape, "center": list(centre)})
    return json.dumps(
        {
            "bounds_min": list(bounds[0]),
            "bounds_max": list(bounds[1]),
            "obstacles": obs,
            "robot_radius": robot_radius,
        }
    )


@pytest.fixture(scope="session")
def rover_setup():
    """The TurtleBot-like rover in a 3 m room with one post (the README's)."""
    world = lbcbf.World.from_json(world_json(([0, 0], [3, 3]), [("ball", (1.5, 1.5), 0.25)], 0.25))
    model = lbcbf.Rover.hardware()
    clf = lbcbf.RoverClf(a_m=model.a_m)
    mm = lbcbf.MarginMap(world, clf, b=0.1, spacing=0.05)
    return world, model, clf, mm


@pytest.fixture(scope="session")
def multirotor_setup():
    """The planar multirotor with the paper's LQR weights in a 10 m box."""
    world = lbcbf.World.from_json(
        world_json(
            ([0, 0], [10, 10]),
            [("square", (3.0, 3.0), 1.0), ("square", (6.5, 5.0), 1.0), ("square", (4.0, 7.5), 1.0)],
            0.25,
        )
    )
    model = lbcbf.Multirotor()
    clf = lbcbf.LqrClf(model, 10 * np.eye(6), 10 * np.eye(2))
    mm = lbcbf.MarginMap(world, clf, b=6.0, spacing=0.5, inflation="inf_norm_box")
    return world, model, clf, mm


def safe_states(mm, clf_n, rng, k, lo, hi):
    """`k` states drawn uniformly in the box [lo, hi] with h(x) >= 0."""
    out = []
    while len(out) < k:
        x = rng.uniform(lo, hi)
        h, _ = mm.h_max(x)
        if h >= 0:
            out.append(x)
    return np.array(out).reshape(k, clf_n)
