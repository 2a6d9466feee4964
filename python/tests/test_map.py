"""World.from_map: a map_server map written here, W(q) over its cells, the
filter on it, and the typed errors."""

import numpy as np
import pytest

import lbcbf


def write_map(tmp_path, name="room", origin="[0.0, 0.0, 0.0]", extra=""):
    w, h = 40, 30  # 2 m x 1.5 m at 0.05 m
    px = np.full((h, w), 254, dtype=np.uint8)
    px[0, :] = px[-1, :] = px[:, 0] = px[:, -1] = 0  # walls
    px[10:20, 18:22] = 0  # a post
    px[2:6, 30:36] = 205  # unknown
    (tmp_path / f"{name}.pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + px.tobytes())
    y = tmp_path / f"{name}.yaml"
    y.write_text(f"image: {name}.pgm\nresolution: 0.05\norigin: {origin}\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}")
    return y


def test_from_map_and_filter(tmp_path):
    world = lbcbf.World.from_map(write_map(tmp_path, origin="[1.0, -2.0, 0.0]"), robot_radius=0.1)
    assert world.map_shape == (40, 30, 0.05)
    (lo, hi) = world.bounds
    assert lo[0] >= 1.0 and hi[0] <= 3.0 and lo[1] >= -2.0 and hi[1] <= -0.5
    model = lbcbf.Rover.hardware()
    clf = lbcbf.RoverClf(a_m=model.a_m)
    mm = lbcbf.MarginMap(world, clf, b=0.1, spacing=0.05)
    assert 0 < mm.kept.sum() < len(mm)
    # every kept point's robot disk clears the post (cells 18..22 x 10..20)
    post_lo, post_hi = np.array([1.0 + 18 * 0.05, -2.0 + (30 - 20) * 0.05]), np.array([1.0 + 22 * 0.05, -2.0 + (30 - 10) * 0.05])
    for q in mm.points[mm.kept]:
        gap = np.maximum(np.maximum(post_lo - q, q - post_hi), 0.0)
        assert np.linalg.norm(gap) > 0.1
    f = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0, period=0.02)
    x = np.array([1.5, -1.25, 0.15, 0.0])  # 0.4 m from the post at 0.15 m/s, heading at it
    u, info = f.step(0.0, x, [0.18, 0.0])
    assert info["status"] == "modified" and u[0] < 0.18
    # the cell spacing must be whole cells
    with pytest.raises(lbcbf.FilterError, match="whole number"):
        lbcbf.MarginMap(world, clf, b=0.1, spacing=0.07)
    mm2 = lbcbf.MarginMap(world, clf, b=0.1, spacing=0.1)
    assert len(mm2) < len(mm)


def test_map_errors(tmp_path):
    with pytest.raises(lbcbf.MapError, match="cannot read"):
        lbcbf.World.from_map(tmp_path / "none.yaml", 0.1)
    y = write_map(tmp_path, origin="[0.0, 0.0, 0.5]")
    with pytest.raises(lbcbf.MapError, match="yaw"):
        lbcbf.World.from_map(y, 0.1)
    y = write_map(tmp_path, name="neg", extra="negate: 3\n")
    with pytest.raises(lbcbf.MapError, match="negate"):
        lbcbf.World.from_map(y, 0.1)
    y = write_map(tmp_path, name="ok")
    with pytest.raises(lbcbf.GeometryError):
        lbcbf.World.from_map(y, -0.1)
    assert issubclass(lbcbf.MapError, ValueError)
