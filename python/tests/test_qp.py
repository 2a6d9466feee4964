"""The exact CBF-QP against a plain numpy enumeration of the KKT points."""

import itertools

import numpy as np
import pytest

import lbcbf


def enumerate_qp(a, c, u_ref, lo, hi):
    """min |u - u_ref|^2 s.t. a.u >= c, lo <= u <= hi by enumerating every
    active set (each coordinate free, at lo or at hi; the CBF row active or
    not): the minimiser of a convex QP is the best feasible candidate."""
    m = len(u_ref)
    best = None
    for fixed in itertools.product((None, "lo", "hi"), repeat=m):
        for row in (False, True):
            u = np.where([f == "lo" for f in fixed], lo, np.where([f == "hi" for f in fixed], hi, u_ref))
            free = np.array([f is None for f in fixed])
            if row:
                af = a[free]
                if af @ af < 1e-14:
                    continue
                # project the free coordinates onto a.u = c
                rest = c - a[~free] @ u[~free]
                uf = u_ref[free] + (rest - af @ u_ref[free]) / (af @ af) * af
                u = u.copy()
                u[free] = uf
            tol = 1e-9 * (1 + abs(c))
            if np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12) and a @ u >= c - tol:
                cost = np.sum((u - u_ref) ** 2)
                if best is None or cost < best[0] - 1e-15:
                    best = (cost, u)
    return best


@pytest.mark.parametrize("m", [1, 2, 3])
def test_matches_enumeration(m):
    rng = np.random.default_rng(m)
    checked = infeasible = 0
    for _ in range(2000):
        lo = rng.uniform(-2, 0, m)
        hi = lo + rng.uniform(0.1, 3, m)
        a = rng.normal(size=m)
        u_ref = rng.uniform(lo - 1, hi + 1)
        # c around the range of a.u over the box, so every case occurs
        span = np.sum(np.abs(a) * (hi - lo)) / 2
        mid = a @ (lo + hi) / 2
        c = mid + rng.uniform(-1.5, 1.5) * span
        u, feasible = lbcbf.cbf_qp(a, c, u_ref, lo, hi)
        assert np.all(u >= lo) and np.all(u <= hi), "u outside U"
        best = enumerate_qp(a, c, u_ref, lo, hi)
        if best is None:
            infeasible += 1
            assert not feasible
            # the fallback maximises a.u over the box (up to 1e-9 of its range)
            amax = np.sum(np.where(a > 0, a * hi, a * lo))
            assert a @ u >= amax - 1e-9 * (2 * span) - 1e-12
        else:
            checked += 1
            assert feasible
            assert np.allclose(u, best[1], atol=1e-9), (a, c, u_ref, lo, hi, u, best[1])
    assert checked > 500 and infeasible > 50


def test_qp_rejects_bad_input():
    ok = dict(a=[1.0, 0.0], c=0.0, u_ref=[0.0, 0.0], u_min=[-1.0, -1.0], u_max=[1.0, 1.0])
    for key, bad in [
        ("a", [np.nan, 0.0]),
        ("u_ref", [0.0, np.inf]),
        ("u_min", [2.0, -1.0]),  # empty box
        ("a", [1.0, 0.0, 0.0]),  # wrong length
        ("c", np.nan),
    ]:
        args = dict(ok, **{key: bad})
        with pytest.raises(lbcbf.LbcbfError):
            lbcbf.cbf_qp(args["a"], args["c"], args["u_ref"], args["u_min"], args["u_max"])
    with pytest.raises(lbcbf.LbcbfError):
        lbcbf.cbf_qp(np.ones(4), 0.0, np.zeros(4), -np.ones(4), np.ones(4))
    with pytest.raises((TypeError, ValueError)):
        lbcbf.cbf_qp(["x", "y"], 0.0, [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0])
    with pytest.raises((TypeError, ValueError)):
        lbcbf.cbf_qp(np.zeros((2, 2)), 0.0, [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0])
