"""A rectangular robot through a row of posts with a footprint cover: the
numpy loop keeps the exact rectangle clear of every post and h >= 0, where
the covering disk does not fit the gap at all; bad arguments raise."""

import numpy as np
import pytest

import lbcbf
from conftest import world_json

LENGTH, WIDTH = 0.5, 0.3
POST = 0.075


def rect_clearance(p, theta, c, r):
    """The rectangle at pose (p, theta) against a disk (c, r), in numpy."""
    d = np.asarray(c) - np.asarray(p)
    s, co = np.sin(theta), np.cos(theta)
    b = np.array([co * d[0] + s * d[1], -s * d[0] + co * d[1]])
    q = np.abs(b) - [LENGTH / 2, WIDTH / 2]
    return np.linalg.norm(np.maximum(q, 0)) + min(max(q[0], q[1]), 0) - r


def posts():
    """A wall of posts across y = 2 with one gap 0.5 m wide at x = 1.5."""
    left = [1.175 - 0.15 * k for k in range(8)]
    return [(x, 2.0) for x in left] + [(3.0 - x, 2.0) for x in left]


def test_the_rectangle_passes_a_gap_its_disk_does_not():
    cs = posts()
    world = lbcbf.World.from_json(world_json(([0, 0], [3, 4]), [("ball", c, POST) for c in cs], 0.0))
    model = lbcbf.Rover(a_m=1.0, omega_m=1.5)
    clf = lbcbf.RoverClf(a_m=1.0, mu_v=0.1, mu_theta=0.05)
    fp = lbcbf.Footprint.rectangle(LENGTH, WIDTH, disks=3)
    assert len(fp.disks) == 3 and fp.circumradius >= np.hypot(LENGTH, WIDTH) / 2 - 1e-12
    layers = lbcbf.HeadingLayers(world, clf, fp, b=1.0, spacing=0.025, layers=16)
    assert len(layers.headings) == 16 and min(layers.kept) > 0
    f = lbcbf.SafetyFilter(model, clf, layers, gamma=5.0, period=0.02)
    x = np.array([1.5, 0.8, 0.0, np.pi / 2])
    dt, sub = 0.02, 10
    min_h, min_clear, used = np.inf, np.inf, set()
    for k in range(1000):
        d = np.array([1.5, 3.5]) - x[:2]
        e = (np.arctan2(d[1], d[0]) - x[3] + np.pi) % (2 * np.pi) - np.pi
        u_ref = np.clip([2 * (0.8 * np.cos(e) - x[2]), 3 * e], [-1, -1.5], [1, 1.5])
        u, info = f.step(k * dt, x, u_ref)
        used.add(info["layer"])
        for _ in range(sub):  # the rover by RK4, in numpy
            h = dt / sub

            def rhs(y):
                return np.array([y[2] * np.cos(y[3]), y[2] * np.sin(y[3]), u[0], u[1]])

            k1 = rhs(x)
            k2 = rhs(x + h / 2 * k1)
            k3 = rhs(x + h / 2 * k2)
            k4 = rhs(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            min_clear = min(min_clear, min(rect_clearance(x[:2], x[3], c, POST) for c in cs))
        min_h = min(min_h, info["h"])
    assert min_clear > 0, min_clear
    assert min_h >= 0, min_h
    assert x[1] > 2.5, f"the rectangle did not pass the gap: {x}"
    assert None not in used
    # the covering disk (r = circumradius) has no free point in the gap
    disk_world = lbcbf.World.from_json(
        world_json(([0, 0], [3, 4]), [("ball", c, POST) for c in cs], fp.circumradius)
    )
    mm = lbcbf.MarginMap(disk_world, clf, b=1.0, spacing=0.025)
    W = mm.W.reshape(-1, 120)  # 120 points a row: x in (0, 3) at 0.025
    assert W[76:84, 56:64].max() <= 0  # rows about y = 2, columns about x = 1.5


def test_bad_arguments_raise():
    world = lbcbf.World.from_json(world_json(([0, 0], [3, 3]), [("ball", (1.5, 1.5), 0.2)], 0.0))
    clf = lbcbf.RoverClf(a_m=1.0)
    with pytest.raises(ValueError):
        lbcbf.Footprint.rectangle(0.5, 0.3, disks=0)
    with pytest.raises(ValueError):
        lbcbf.Footprint([(0.0, 0.0, -1.0)])
    fp = lbcbf.Footprint.rectangle(0.5, 0.3)
    with pytest.raises(ValueError):
        lbcbf.HeadingLayers(world, clf, fp, b=1.0, spacing=0.05, layers=0)
    with pytest.raises(ValueError):
        lbcbf.HeadingLayers(world, lbcbf.LqrClf(lbcbf.Multirotor(), np.eye(6), np.eye(2)), fp, b=1.0, spacing=0.05)
    layers = lbcbf.HeadingLayers(world, clf, fp, b=1.0, spacing=0.05, layers=4)
    with pytest.raises(ValueError):  # another CLF than the layers'
        lbcbf.SafetyFilter(lbcbf.Rover(), lbcbf.RoverClf(a_m=1.0, mu_v=0.5), layers)
    with pytest.raises(ValueError):  # not the rover
        lbcbf.SafetyFilter(lbcbf.Multirotor(), clf, layers)
