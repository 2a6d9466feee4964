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
    # the cell cap, read from the image header: a 40-byte file that says
    # 100,000 x 100,000 pixels, and the room under a cap below its 1,200
    (tmp_path / "huge.pgm").write_bytes(b"P5\n100000 100000\n255\n")
    (tmp_path / "huge.yaml").write_text("image: huge.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n")
    with pytest.raises(lbcbf.MapError, match="exceeds the limit of 64000000"):
        lbcbf.World.from_map(tmp_path / "huge.yaml", 0.1)
    with pytest.raises(lbcbf.MapError, match="1200 cells exceeds the limit of 1199"):
        lbcbf.World.from_map(y, 0.1, max_cells=1199)
    assert lbcbf.World.from_map(y, 0.1, max_cells=1200).map_shape == (40, 30, 0.05)


def test_set_scan_brakes_for_a_return_and_clears(tmp_path):
    """A scan return ahead of the robot lowers W there: the filter that let
    the reference through brakes, and clearing the scan gives it back."""
    world = lbcbf.World.from_map(write_map(tmp_path), robot_radius=0.1)
    model = lbcbf.Rover.hardware()
    clf = lbcbf.RoverClf(a_m=model.a_m)
    mm = lbcbf.MarginMap(world, clf, b=0.1, spacing=0.05)
    f = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0)
    x = np.array([0.5, 0.35, 0.1, 0.0])  # below the post, heading +x along free floor
    u_ref = [0.05, 0.0]
    u0, info0 = f.step(0.0, x, u_ref)
    assert info0["status"] == "nominal"
    touched = f.set_scan(np.array([[0.72, 0.35], [0.74, 0.37]]), 0.03)
    assert touched > 0
    f.reset()
    u1, info1 = f.step(0.0, x, u_ref)
    assert info1["status"] == "modified" and u1[0] < u0[0]
    assert info1["h"] < info0["h"]
    assert f.set_scan(np.empty((0, 2)), 0.03) > 0  # cleared: those points again
    f.reset()
    u2, info2 = f.step(0.0, x, u_ref)
    assert info2["status"] == "nominal" and np.allclose(u2, u0)
    # typed errors, and the map is left as it was
    with pytest.raises(lbcbf.GridError):
        f.set_scan(np.array([[np.nan, 0.3]]), 0.03)
    with pytest.raises(lbcbf.GridError):
        f.set_scan(np.array([[0.7, 0.3]]), -1.0)
    with pytest.raises(lbcbf.FilterError, match="shape"):
        f.set_scan(np.zeros((2, 3)), 0.03)
    f.reset()
    assert f.step(0.0, x, u_ref)[1]["status"] == "nominal"


def test_the_braking_fallback_stops_a_rover_that_a_scan_put_outside_c(tmp_path, multirotor_setup):
    """A return right ahead leaves no input that meets the condition: with
    ``fallback="brake"`` the filter brakes at ``a_m`` without turning (the
    rover's braking input); the multirotor has none and is refused."""
    world = lbcbf.World.from_map(write_map(tmp_path), robot_radius=0.1)
    model = lbcbf.Rover.hardware()
    clf = lbcbf.RoverClf(a_m=model.a_m)
    mm = lbcbf.MarginMap(world, clf, b=0.1, spacing=0.05)
    x = np.array([0.5, 0.35, 0.1, 0.0])
    u_ref = [0.05, 0.3]
    outs = {}
    for fallback in ("ascent", "brake"):
        f = lbcbf.SafetyFilter(model, clf, mm, gamma=1.0, period=0.02, fallback=fallback)
        f.step(0.0, x, u_ref)
        f.set_scan(np.array([[0.66, 0.35]]), 0.03)
        outs[fallback] = f.step(0.02, x, u_ref)
    u, info = outs["brake"]
    assert info["status"] == "fallback" and not info["guaranteed"]
    assert np.allclose(u, [-model.a_m, 0.0])
    assert outs["ascent"][1]["status"] == "fallback"
    with pytest.raises(lbcbf.FilterError, match="fallback"):
        lbcbf.SafetyFilter(model, clf, mm, fallback="stop")
    _, m6, c6, mm6 = multirotor_setup
    with pytest.raises(lbcbf.FilterError, match="no braking input"):
        lbcbf.SafetyFilter(m6, c6, mm6, fallback="brake")
