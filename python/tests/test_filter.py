"""The filter from Python: batch = step row by row, a closed loop against the
Rust run (lbcbf-sim), invariance in a numpy loop, a user model against the
built-in one, no memory growth."""

import os

import numpy as np
import pytest

import lbcbf
from conftest import safe_states

ROVER_BOX = ([0.3, 0.3, -0.15, -np.pi], [2.7, 2.7, 0.15, np.pi])
MR_BOX = ([0.5, -0.5, 0.5, -0.5, -0.3, -0.3], [9.5, 0.5, 9.5, 0.5, 0.3, 0.3])


def rover_rhs(x, u):
    """The rover (25) in numpy, independent of the crates' model."""
    px, py, v, th = x
    return np.array([v * np.cos(th), v * np.sin(th), u[0], u[1]])


def multirotor_f(x):
    """The planar multirotor (18) drift in numpy (g = 2)."""
    return np.array([x[1], 0.0, x[3], -2.0, x[5], 0.0])


def multirotor_g(x):
    s, c = np.sin(x[4]), np.cos(x[4])
    return np.array([[0, 0], [s, s], [0, 0], [c, c], [0, 0], [1.0, -1.0]])


def test_model_values_match_numpy():
    rng = np.random.default_rng(1)
    rover, mr = lbcbf.Rover(), lbcbf.Multirotor()
    for _ in range(100):
        x, u = rng.normal(size=4), rng.normal(size=2)
        assert np.allclose(rover.dynamics(x, u), rover_rhs(x, u), atol=1e-14)
        y = rng.normal(size=6)
        assert np.allclose(mr.f(y), multirotor_f(y), atol=1e-14)
        assert np.allclose(mr.g(y), multirotor_g(y), atol=1e-14)
    assert np.array_equal(mr.u_min, [0, 0]) and np.array_equal(mr.u_max, [2, 2])
    assert np.array_equal(lbcbf.Rover.hardware().u_max, [0.18, 1.4])


@pytest.mark.parametrize("setup,box", [("rover_setup", ROVER_BOX), ("multirotor_setup", MR_BOX)])
def test_step_batch_equals_step_row_by_row(request, setup, box):
    world, model, clf, mm = request.getfixturevalue(setup)
    rng = np.random.default_rng(7)
    X = safe_states(mm, model.n, rng, 600, *box)  # > 256 rows: the parallel path
    U = rng.uniform(model.u_min - 0.2, model.u_max + 0.2, (len(X), model.m))
    batch = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0)
    got, info = batch.step_batch(0.0, X, U, return_info=True)
    assert batch.active is None  # the batch leaves the filter's own state alone
    one = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0)
    codes = {"nominal": 0, "modified": 1, "fallback": 2}
    for i in range(len(X)):
        one.reset()
        u, d = one.step(0.0, X[i], U[i])
        assert np.array_equal(got[i], u), i
        assert info["index"][i] == d["index"] and info["h"][i] == d["h"]
        assert info["status"][i] == codes[d["status"]]
    assert np.all(got >= model.u_min) and np.all(got <= model.u_max)
    # small batches (serial path) and Fortran-ordered input agree too
    small = batch.step_batch(0.0, np.asfortranarray(X[:10]), U[:10])
    assert np.array_equal(small, got[:10])


def test_step_batch_errors_name_the_row(rover_setup):
    world, model, clf, mm = rover_setup
    f = lbcbf.SafetyFilter(model, clf, mm)
    X = np.tile([0.5, 0.5, 0.0, 0.0], (300, 1))
    U = np.zeros((300, 2))
    X[123, 0] = np.nan
    X[200] = [1.5, 1.5, 0.0, 0.0]  # inside the post: outside C
    with pytest.raises(lbcbf.FilterError, match="row 123"):
        f.step_batch(0.0, X, U)
    u, info = f.step_batch(0.0, X, U, return_info=True, errors="nan")
    assert np.isnan(u[123]).all() and np.isnan(u[200]).all()
    assert info["status"][123] == -1 and info["index"][200] == -1
    assert np.isfinite(np.delete(u, [123, 200], axis=0)).all()
    with pytest.raises(lbcbf.LbcbfError):
        f.step_batch(0.0, X, U, errors="ignore")
    with pytest.raises(lbcbf.LbcbfError):
        f.step_batch(0.0, X[:, :3], U)
    with pytest.raises(lbcbf.LbcbfError):
        f.step_batch(0.0, X, U[:10])


def rk4(x, u, dt, steps, h_of):
    """Integrates the numpy rover over dt with `steps` RK4 steps; returns the
    end state and the smallest h seen at the sub-steps."""
    hmin = np.inf
    k = dt / steps
    for _ in range(steps):
        k1 = rover_rhs(x, u)
        k2 = rover_rhs(x + k / 2 * k1, u)
        k3 = rover_rhs(x + k / 2 * k2, u)
        k4 = rover_rhs(x + k * k3, u)
        x = x + k / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        hmin = min(hmin, h_of(x))
    return x, hmin


def test_closed_loop_matches_the_rust_run(rover_setup):
    """The same 50 Hz zero-order-hold loop, once in numpy (RK4 plant, the
    filter called from Python) and once in Rust (lbcbf-sim, Dormand-Prince
    at 1e-10): the states agree at every tick."""
    world, model, clf, mm = rover_setup
    rate, horizon = 50.0, 6.0
    x0, u_ref = np.array([0.5, 1.45, 0.0, 0.0]), np.array([0.18, 0.0])
    f = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0, period=1 / rate)
    rust = f.simulate(world, x0, u_ref, horizon, rate_hz=rate, rtol=1e-10, atol=1e-10)
    assert rust["collision_time"] is None and rust["dense_min_h"] >= 0
    f.reset()
    x, ticks = x0.copy(), int(round(horizon * rate))
    hmin, err = np.inf, 0.0
    for k in range(ticks):
        t = k / rate
        j = np.argmin(np.abs(rust["t"] - t))
        assert abs(rust["t"][j] - t) < 1e-9
        err = max(err, np.max(np.abs(rust["x"][j] - x)))
        u, info = f.step(t, x, u_ref)
        x, h = rk4(x, u, 1 / rate, 40, lambda y: mm.h_max(y)[0])
        hmin = min(hmin, h)
    assert err < 1e-7, err
    assert hmin >= 0.0, hmin  # between samples too (the sampled-data filter)
    assert x[0] < 1.5 - 0.5  # it stopped in front of the post


def test_invariance_in_a_numpy_loop(rover_setup):
    """Random safe starts and constant references, 50 Hz hold, delay 20 ms
    unknown to nobody: h >= 0 at every RK4 sub-step, no collision."""
    world, model, clf, mm = rover_setup
    rng = np.random.default_rng(3)
    rate = 50.0
    starts = safe_states(mm, 4, rng, 12, *ROVER_BOX)
    f = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0, period=1 / rate)
    for x in starts:
        f.reset()
        u_ref = rng.uniform(model.u_min, model.u_max)
        for k in range(int(3 * rate)):
            u, info = f.step(k / rate, x, u_ref)
            assert np.all(u >= model.u_min) and np.all(u <= model.u_max)
            x, h = rk4(x, u, 1 / rate, 10, lambda y: mm.h_max(y)[0])
            assert h >= 0.0, (k, h)
            assert not world.in_collision(x[:2])


def test_user_model_matches_the_built_in_one(multirotor_setup):
    """The multirotor written in numpy as an lbcbf.Model: its finite-difference
    LQR matches the exact one, and with the same CLF and map the filter gives
    the built-in model's inputs."""
    world, model, clf, mm = multirotor_setup
    user = lbcbf.Model(multirotor_f, multirotor_g, 6, [0, 0], [2, 2], positions=[0, 2], u_eq=[1, 1])
    assert user.n == 6 and user.m == 2
    user_clf = lbcbf.LqrClf(user, 10 * np.eye(6), 10 * np.eye(2))
    assert np.allclose(user_clf.S, clf.S, rtol=1e-6, atol=1e-8)
    assert np.allclose(user_clf.K, clf.K, rtol=1e-6, atol=1e-8)
    a = lbcbf.SafetyFilter(model, clf, mm, gamma=10.0)
    b = lbcbf.SafetyFilter(user, clf, mm, gamma=10.0)
    rng = np.random.default_rng(11)
    X = safe_states(mm, 6, rng, 200, *MR_BOX)
    for i, x in enumerate(X):
        a.reset()
        b.reset()
        u_ref = rng.uniform(-0.5, 2.5, 2)
        ua, da = a.step(0.0, x, u_ref)
        ub, db = b.step(0.0, x, u_ref)
        assert da["index"] == db["index"] and np.allclose(ua, ub, atol=1e-12), i
    # the batch works for user models too (serially)
    U = np.tile([1.0, 1.0], (len(X), 1))
    assert np.allclose(b.step_batch(0.0, X, U), a.step_batch(0.0, X, U), atol=1e-12)


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc")
def test_no_memory_growth_over_a_million_steps(rover_setup):
    world, model, clf, mm = rover_setup
    f = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0)
    x, r = np.array([0.7, 1.5, 0.15, 0.0]), np.array([0.18, 0.0])
    step = f.step
    for i in range(20_000):
        step(i * 1e-3, x, r)
    before = rss_bytes()
    for i in range(20_000, 1_020_000):
        step(i * 1e-3, x, r)
    grown = rss_bytes() - before
    assert grown < 2 * 1024 * 1024, f"RSS grew by {grown} bytes over 1e6 steps"
