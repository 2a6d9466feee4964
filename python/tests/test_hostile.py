"""Every hostile input raises a Python exception (never a crash, never a
silent NaN): lbcbf.LbcbfError subclasses for what the crates reject,
TypeError/ValueError where numpy cannot read the argument at all."""

import json

import numpy as np
import pytest

import lbcbf
from conftest import world_json

READ_ERRORS = (TypeError, ValueError)


def test_error_classes():
    for name in ["DynamicsError", "LyapunovError", "GeometryError", "GridError", "FilterError", "SimError"]:
        cls = getattr(lbcbf, name)
        assert issubclass(cls, lbcbf.LbcbfError) and issubclass(cls, ValueError)
        assert cls.__name__ == name


def test_step_inputs(rover_setup):
    world, model, clf, mm = rover_setup
    f = lbcbf.SafetyFilter(model, clf, mm)
    x, r = np.array([0.5, 0.5, 0.0, 0.0]), np.array([0.1, 0.0])
    for bad_x, bad_r in [
        ([np.nan, 0.5, 0, 0], r),
        ([np.inf, 0.5, 0, 0], r),
        (x, [0.1, np.nan]),
        ([0.5, 0.5, 0.0], r),  # wrong length
        (np.zeros(5), r),
        (x, [0.1]),
    ]:
        with pytest.raises(lbcbf.FilterError):
            f.step(0.0, bad_x, bad_r)
    for bad in [np.zeros((2, 2)), "abcd", None, ["a", "b", "c", "d"], object()]:
        with pytest.raises(READ_ERRORS):
            f.step(0.0, bad, r)
    with pytest.raises(lbcbf.FilterError):
        f.step(np.nan, x, r)
    with pytest.raises(lbcbf.FilterError, match="outside the safe set"):
        f.step(0.0, [1.5, 1.5, 0.0, 0.0], r)  # inside the post
    u, _ = f.step(1.0, x, r)
    with pytest.raises(lbcbf.FilterError, match="backwards"):
        f.step(0.5, x, r)
    # integer arrays and lists are converted, not rejected
    u2, _ = f.step(2.0, [0.5, 0.5, 0, 0], np.array([0, 0]))
    assert u2.dtype == np.float64


def test_filter_settings(rover_setup, multirotor_setup):
    world, model, clf, mm = rover_setup
    for kw in [
        dict(gamma=-1.0),
        dict(gamma=np.nan),
        dict(delta_t=-0.1),
        dict(period=-0.01),
        dict(period=0.01, delay=-1.0),
        dict(period=0.01, lag=np.inf),
        dict(period=0.01, slew=-1.0),
        dict(selection="hysteresis", eta=-1.0),
    ]:
        with pytest.raises(lbcbf.FilterError):
            lbcbf.SafetyFilter(model, clf, mm, **kw)
    with pytest.raises(lbcbf.FilterError, match="selection"):
        lbcbf.SafetyFilter(model, clf, mm, selection="min_h")
    mworld, mmodel, mclf, mmm = multirotor_setup
    with pytest.raises(lbcbf.FilterError, match="no filter"):
        lbcbf.SafetyFilter(model, mclf, mm)  # rover with the multirotor's CLF
    with pytest.raises(lbcbf.GridError):
        lbcbf.SafetyFilter(model, lbcbf.RoverClf(a_m=0.5), mm)  # map built for another CLF
    with pytest.raises(lbcbf.FilterError):
        lbcbf.SafetyFilter("rover", clf, mm)
    with pytest.raises(TypeError):
        lbcbf.SafetyFilter(model, clf, "map")


def test_models_and_clfs():
    for make in [
        lambda: lbcbf.Rover(a_m=-1.0),
        lambda: lbcbf.Rover(omega_m=np.nan),
        lambda: lbcbf.Multirotor(thrust_max=0.0),
        lambda: lbcbf.CartPole(l=-0.5),
        lambda: lbcbf.RoverClf(mu_v=0.0),
    ]:
        with pytest.raises((lbcbf.DynamicsError, lbcbf.LyapunovError)):
            make()
    mr = lbcbf.Multirotor()
    with pytest.raises(lbcbf.FilterError, match="shape"):
        lbcbf.LqrClf(mr, np.eye(5), np.eye(2))
    with pytest.raises(lbcbf.LyapunovError):
        lbcbf.LqrClf(mr, -np.eye(6), np.eye(2))  # not positive definite
    with pytest.raises(lbcbf.LyapunovError):
        lbcbf.LqrClf(mr, np.eye(6), np.array([[1.0, np.nan], [0.0, 1.0]]))
    with pytest.raises(lbcbf.LyapunovError):
        lbcbf.LqrClf(lbcbf.Rover(), np.eye(4), np.eye(2))  # not stabilisable
    with pytest.raises(lbcbf.FilterError):
        mr.f(np.zeros(4))


def test_worlds_and_maps(rover_setup):
    world, model, clf, mm = rover_setup
    for text in [
        "{",
        "[]",
        json.dumps({"bounds_min": [0, 0], "bounds_max": [0, 3], "obstacles": [], "robot_radius": 0.1}),
        json.dumps({"bounds_min": [0, 0], "bounds_max": [3, 3], "obstacles": [], "robot_radius": -0.1}),
        world_json(([0, 0], [3, 3]), [("ball", (9.0, 9.0), 0.2)], 0.1),  # outside the bounds
        world_json(([0, 0], [3, 3]), [("ball", (1.0, 1.0), -0.2)], 0.1),
    ]:
        with pytest.raises(lbcbf.GeometryError):
            lbcbf.World.from_json(text)
    for kw in [dict(spacing=0.0), dict(spacing=-1.0), dict(spacing=np.nan), dict(b=-1.0), dict(epsilon=-1.0)]:
        args = {"b": 0.1, "spacing": 0.05, **kw}
        with pytest.raises(lbcbf.GridError):
            lbcbf.MarginMap(world, clf, **args)
    for kw in [dict(inflation="round"), dict(alignment="corners"), dict(argmax_index="kd")]:
        with pytest.raises(lbcbf.FilterError):
            lbcbf.MarginMap(world, clf, 0.1, 0.05, **kw)
    with pytest.raises(lbcbf.GridError):
        lbcbf.MarginMap(world, clf, 0.1, 1e-6)  # too many cells
    with pytest.raises(lbcbf.FilterError):
        mm.h(np.zeros(4), 10**9)


def test_user_model_errors():
    f = lambda x: np.array([x[2], x[3], 0.0, 0.0])  # noqa: E731
    g = lambda x: np.array([[0, 0], [0, 0], [1.0, 0], [0, 1.0]])  # noqa: E731
    ok = dict(n=4, u_min=[-1, -1], u_max=[1, 1], positions=[0, 1])
    lbcbf.Model(f, g, **ok)
    with pytest.raises(lbcbf.FilterError, match="support"):
        lbcbf.Model(f, g, 5, [-1, -1], [1, 1], [0, 1])
    with pytest.raises(lbcbf.LbcbfError):
        lbcbf.Model(f, g, 4, [-1, -1], [1], [0, 1])
    with pytest.raises(lbcbf.DynamicsError):
        lbcbf.Model(f, g, 4, [1, 1], [-1, -1], [0, 1])  # empty box
    with pytest.raises(lbcbf.DynamicsError):
        lbcbf.Model(f, g, 4, [-1, -1], [1, 1], [0, 7])  # no such coordinate
    with pytest.raises(lbcbf.FilterError, match="equilibrium"):
        lbcbf.Model(lambda x: np.ones(4), g, **ok)
    with pytest.raises(lbcbf.FilterError, match="returned 3 values"):
        lbcbf.Model(lambda x: np.zeros(3), g, **ok)
    with pytest.raises(ZeroDivisionError):
        lbcbf.Model(lambda x: 1 / 0, g, **ok)

    # an error raised inside a step surfaces from that step
    calls = {"n": 0}

    def flaky(x):
        calls["n"] += 1
        if calls["n"] > 50:
            raise RuntimeError("sensor died")
        return f(x)

    user = lbcbf.Model(flaky, g, **ok)
    clf = lbcbf.LqrClf(user, np.eye(4), np.eye(2))
    world = lbcbf.World.from_json(world_json(([0, 0], [4, 4]), [("square", (2.0, 2.0), 0.5)], 0.1))
    mm = lbcbf.MarginMap(world, clf, 0.5, 0.25)
    filt = lbcbf.SafetyFilter(user, clf, mm)
    with pytest.raises(RuntimeError, match="sensor died"):
        for k in range(100):
            filt.step(k * 0.01, [0.5, 0.5, 0.0, 0.0], [0.0, 0.0])
    with pytest.raises(lbcbf.FilterError, match="sampled timing"):
        lbcbf.SafetyFilter(lbcbf.Model(f, g, **ok), clf, mm, period=0.01)
    with pytest.raises(lbcbf.FilterError):
        lbcbf.certify(user, clf, 0.5, time_budget=1.0)


def test_certify():
    cp = lbcbf.CartPole()
    clf = lbcbf.LqrClf(cp, np.eye(4), np.eye(1))
    cert = lbcbf.certify(cp, clf, 0.05, time_budget=60.0)
    assert cert["outcome"] == "certified" and cert["b"] == 0.05 and cert["max_upper_bound"] <= 0
    big = lbcbf.certify(cp, clf, 50.0, time_budget=20.0)
    assert big["outcome"] in ("counterexample", "inconclusive")
    if big["outcome"] == "counterexample":
        assert big["value"] > 0 and big["v"] <= 50.0
    rover = lbcbf.Rover()
    rclf = lbcbf.RoverClf()
    box = ([-1.0, -1.0, 0.2, -3.2], [1.0, 1.0, 1.0, 3.2])
    assert lbcbf.certify(rover, rclf, 0.0, box=box, time_budget=60.0)["outcome"] == "certified"
    with pytest.raises(lbcbf.FilterError, match="box"):
        lbcbf.certify(rover, rclf, 1.0)
    with pytest.raises(lbcbf.LyapunovError):
        lbcbf.certify(cp, clf, -1.0)
    with pytest.raises(lbcbf.LyapunovError):
        lbcbf.certify(cp, clf, 0.1, time_budget=0.0)
