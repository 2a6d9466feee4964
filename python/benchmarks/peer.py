"""The filter from Python beside a CBF-QP written the way Python users write
it today (cvxpy, with OSQP and with Clarabel) and beside CBFpy (JAX and
qpax, the CBF library of this field's Python users), timed in one run on
the same states: the planar multirotor (paper V-A), Q = R = 10 I, b = 6,
gamma = 10.

    pip install cvxpy cbfpy   # only for this benchmark
    python python/benchmarks/peer.py [--states 1000000] [--peer-states 300]

Prints a markdown table (medians of repeated runs) and checks that the
peers' solutions agree with the filter's on every state they solved.
"""

import argparse
import json
import os
import statistics
import time

import numpy as np

import lbcbf

GAMMA, B, SPACING = 10.0, 6.0, 0.5


def setup():
    def square(c):
        return {"shape": {"type": "cuboid", "half_extents": [0.5, 0.5]}, "center": c}

    world = lbcbf.World.from_json(
        json.dumps(
            {
                "bounds_min": [0, 0],
                "bounds_max": [10, 10],
                "obstacles": [square([3.0, 3.0]), square([6.5, 5.0]), square([4.0, 7.5])],
                "robot_radius": 0.25,
            }
        )
    )
    model = lbcbf.Multirotor()
    clf = lbcbf.LqrClf(model, 10 * np.eye(6), 10 * np.eye(2))
    mm = lbcbf.MarginMap(world, clf, b=B, spacing=SPACING, inflation="inf_norm_box")
    return world, model, clf, mm


def safe_states(mm, rng, k):
    lo = np.array([0.5, -0.5, 0.5, -0.5, -0.3, -0.3])
    hi = np.array([9.5, 0.5, 9.5, 0.5, 0.3, 0.3])
    X = rng.uniform(lo, hi, (3 * k, 6))
    keep = [x for x in X if mm.h_max(x)[0] >= 0][:k]
    return np.array(keep)


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cvxpy_peer(model, clf, mm, X, U, index, solver):
    """The CBF-QP of the same active CBF h_j, built in numpy and solved by
    cvxpy (a parametrised problem, compiled once, warm-started)."""
    import cvxpy as cp

    u = cp.Variable(2)
    a, c, r = cp.Parameter(2), cp.Parameter(), cp.Parameter(2)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(u - r)), [a @ u >= c, u >= model.u_min, u <= model.u_max])
    W, points = mm.W, mm.points
    out = np.empty_like(U)

    def solve_all():
        for i, x in enumerate(X):
            j = index[i]
            shift = np.zeros(6)
            shift[[0, 2]] = points[j]
            grad = clf.gradient(x - shift)
            h = W[j] - clf.value(x - shift)
            a.value = -grad @ model.g(x)
            c.value = grad @ model.f(x) - GAMMA * h
            r.value = U[i]
            prob.solve(solver=solver, warm_start=True)
            out[i] = u.value

    return solve_all, out


def cbfpy_peer(model, clf, mm, X, U, index):
    """The same CBF row in CBFpy: a ``CBFConfig`` with the model (18), the
    barrier ``h_1(z; q, W) = W - V(z - E q)`` of the active index (its
    ``q`` and ``W`` as the config's static-shape args) and ``alpha(h) =
    gamma h``, the hard-constrained QP (no relaxation) solved by qpax in
    float64, jitted. Returns the per-call loop, the vmapped batch and the
    output array."""
    import os

    os.environ.setdefault("JAX_ENABLE_X64", "True")
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    import jax
    import jax.numpy as jnp
    from cbfpy import CBF, CBFConfig

    jax.config.update("jax_enable_x64", True)
    S = jnp.asarray(clf.S)
    grav = 2.0

    class Multirotor(CBFConfig):
        def __init__(self):
            super().__init__(
                n=6, m=2, u_min=model.u_min, u_max=model.u_max, relax_qp=False, solver_tol=1e-8,
                init_args=(jnp.zeros(2), jnp.zeros(())),
            )

        def f(self, z, *args):
            return jnp.array([z[1], 0.0, z[3], -grav, z[5], 0.0])

        def g(self, z, *args):
            s, c = jnp.sin(z[4]), jnp.cos(z[4])
            return jnp.array([[0.0, 0.0], [s, s], [0.0, 0.0], [c, c], [0.0, 0.0], [1.0, -1.0]])

        def h_1(self, z, q, w):
            y = z - jnp.array([q[0], 0.0, q[1], 0.0, 0.0, 0.0])
            return jnp.array([w - 0.5 * y @ S @ y])

        def alpha(self, h, *args):
            return GAMMA * h

    cbf = CBF.from_config(Multirotor())
    points, W = mm.points, mm.W
    Q = jnp.asarray(points[index])
    Wj = jnp.asarray(W[index])
    Xj, Uj = jnp.asarray(X), jnp.asarray(U)
    one = jax.jit(cbf.safety_filter)
    many = jax.jit(jax.vmap(cbf.safety_filter))
    out = np.empty_like(U)

    def solve_all():
        for i in range(len(X)):
            out[i] = np.asarray(one(Xj[i], Uj[i], Q[i], Wj[i]))

    def batch():
        return np.asarray(many(Xj, Uj, Q, Wj))

    return solve_all, batch, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--states", type=int, default=1_000_000)
    ap.add_argument("--step-states", type=int, default=100_000)
    ap.add_argument("--peer-states", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-peer", action="store_true", help="skip cvxpy and CBFpy")
    ap.add_argument("--markdown", default=None, help="also write the table to this file")
    args = ap.parse_args()
    world, model, clf, mm = setup()
    rng = np.random.default_rng(0)
    base = safe_states(mm, rng, 20_000)
    X = base[rng.integers(0, len(base), args.states)]
    U = rng.uniform(-0.5, 2.5, (args.states, 2))
    f = lbcbf.SafetyFilter(model, clf, mm, gamma=GAMMA)

    # step from Python: one call per state, as a control loop would
    Xs, Us = X[: args.step_states], U[: args.step_states]
    clock = [0.0]

    def steps():
        step, t = f.step, clock[0]
        for i in range(len(Xs)):
            step(t, Xs[i], Us[i])
            t += 1e-3
        clock[0] = t

    steps()  # warm-up
    t_step = median_time(steps, args.repeats) / len(Xs)

    def batch():
        return f.step_batch(0.0, X, U)

    batch()
    t_batch = median_time(batch, args.repeats)
    t_row = t_batch / args.states
    rows = [
        ("`SafetyFilter.step` from Python", f"{t_step * 1e6:.2f} µs / call", f"{1 / t_step / 1e6:.2f} M/s", 1.0),
        (f"`SafetyFilter.step_batch` ({args.states:,} states, 2 cores)", f"{t_row * 1e9:.0f} ns / state", f"{1 / t_row / 1e6:.2f} M/s", t_row / t_step),
    ]
    if not args.no_peer:
        Xp, Up = X[: args.peer_states], U[: args.peer_states]
        ours, info = f.step_batch(0.0, Xp, Up, return_info=True)
        reps = max(1, args.repeats // 2)

        def peer_row(name, run, unit, scale):
            """Times a peer (compiled or warmed up by one call first), checks
            its inputs against lbcbf's, and adds its row."""
            run()
            t_peer = median_time(run, reps) / len(Xp)
            diff = np.max(np.abs(run() - ours), axis=1)
            err, off = float(diff.max()), int(np.sum(diff > 1e-3))
            # cvxpy's two solvers and the crates' clarabel oracle agree with
            # lbcbf's exact QP; a peer that does not is reported, not hidden
            if off > len(Xp) // 100 + 1:
                raise SystemExit(f"{name} disagrees with the filter on {off} of {len(Xp)} states (by up to {err})")
            apart = f"; apart by more than 1e-3 on {off} of them" if off else ""
            rows.append(
                (f"{name} (same CBF row, {len(Xp)} states; largest difference to lbcbf's u: {err:.1e}{apart})",
                 f"{t_peer * scale:.{1 if unit == 'state' else 0}f} µs / {unit}", f"{1 / t_peer / 1e3:.1f} k/s", t_peer / t_step)
            )

        for solver in ("OSQP", "CLARABEL"):
            solve_all, out = cvxpy_peer(model, clf, mm, Xp, Up, info["index"], solver)
            peer_row(f"cvxpy + {solver}", lambda: (solve_all(), out)[1], "call", 1e6)
        solve_all, batch_peer, out = cbfpy_peer(model, clf, mm, Xp, Up, info["index"])
        peer_row("CBFpy + qpax, jitted, per call", lambda: (solve_all(), out)[1], "call", 1e6)
        peer_row(f"CBFpy + qpax, jitted and vmapped over the {len(Xp)} states", batch_peer, "state", 1e6)
    lines = ["| what | median time | throughput | time / `step`'s |", "|---|---|---|---|"]
    lines += [f"| {what} | {t} | {thr} | {ratio:.3g}× |" for what, t, thr, ratio in rows]
    print("\n".join(lines))
    if args.markdown:
        import pathlib
        import platform

        head = (
            f"`python python/benchmarks/peer.py --states {args.states} --step-states {args.step_states} "
            f"--peer-states {args.peer_states} --repeats {args.repeats}` on {platform.machine()}, "
            f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}\n\n"
        )
        pathlib.Path(args.markdown).write_text(head + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
