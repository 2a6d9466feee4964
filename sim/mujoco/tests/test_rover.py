"""The MuJoCo rover harness: its maps and ground truth against
independent checks, identification against a known plant, and the
filter's closed loops on it (no contact; the unfiltered loops collide)."""

import json
import pathlib

import numpy as np
import pytest

import identify
from lbcbf_mujoco import maps, planner, rover, rover_loop
import campaign


def test_boxes_cover_the_blocked_cells_exactly():
    m = maps.generated_room(3)
    b = maps.boxes(m)
    res = m.resolution
    # the areas agree and every blocked cell's centre lies in exactly one box
    assert np.isclose((4 * b[:, 2] * b[:, 3]).sum(), m.blocked.sum() * res * res)
    rows, cols = np.nonzero(m.blocked)
    for r, c in zip(rows[::7], cols[::7]):
        x, y = m.cell_center(r, c)
        inside = (np.abs(x - b[:, 0]) < b[:, 2]) & (np.abs(y - b[:, 1]) < b[:, 3])
        assert inside.sum() == 1
    # and no free cell's centre lies in a box
    rows, cols = np.nonzero(~m.blocked)
    for r, c in zip(rows[::11], cols[::11]):
        x, y = m.cell_center(r, c)
        assert not ((np.abs(x - b[:, 0]) < b[:, 2]) & (np.abs(y - b[:, 1]) < b[:, 3])).any()


def test_map_round_trip_and_shell(tmp_path):
    m = maps.generated_room(4)
    back = maps.load(maps.save(m, tmp_path / "r.yaml"))
    assert (back.blocked == m.blocked).all() and back.resolution == m.resolution
    shell = maps.interior_boxes(m)
    assert 0 < len(shell) and (4 * shell[:, 2] * shell[:, 3]).sum() <= m.blocked.sum() * m.resolution**2 + 1e-12


def test_driving_into_a_wall_is_a_contact_and_clearance_shrinks():
    wall = np.array([[1.0, 0.0, 0.05, 1.0]])  # a wall at x = 0.95 .. 1.05
    sim = rover.RoverSim(wall, np.array([0.4, 0.0, 0.0]))
    c0 = sim.clearance()
    assert np.isclose(c0, 0.95 - 0.4 - rover.CHASSIS_RADIUS, atol=2e-3)
    touched = False
    for _ in range(300):
        sim.send(0.2, 0.0)
        sim.step(0.02)
        touched |= sim.contact()
        if touched:
            break
    assert touched and sim.clearance() < 1e-3


def test_lidar_sees_the_wall_where_it_is():
    wall = np.array([[1.0, 0.0, 0.05, 1.0]])
    sim = rover.RoverSim(wall, np.array([0.0, 0.0, 0.0]))
    hits = sim.scan(360, 3.5, 0.0, np.random.default_rng(0))
    assert len(hits) > 20
    assert np.allclose(hits[:, 0], 0.95, atol=1e-6)


def test_identification_recovers_the_driver_delay():
    # a jump driver (no ramp): the fitted dead time is the 20 ms delay to
    # within the servo's lag (the turn rate) and the 2 ms grid and half a
    # tick of the speed setpoint's staircase (the acceleration)
    steps = identify.step_responses(rover.Driver(delay=0.02, ramp=0.0), rover.Servo())
    assert 0.02 <= steps["turn_rate"]["delay"] <= 0.04, steps
    assert 0.015 <= steps["acceleration"]["delay"] <= 0.04, steps
    for channel in ("acceleration", "turn_rate"):
        assert 0.9 <= steps[channel]["gain"] <= 1.1, steps
    slower = identify.step_responses(rover.Driver(delay=0.05, ramp=0.0), rover.Servo())
    assert slower["turn_rate"]["delay"] >= steps["turn_rate"]["delay"] + 0.025


def test_the_committed_identification_is_what_the_loops_use():
    ident = json.loads(campaign.IDENTIFIED.read_text())
    rov = ident["rover"]
    bound = rov["residual"]["bound"]
    assert len(bound) == 4 and all(b >= m for b, m in zip(bound, rov["residual"]["max"]))
    told = campaign.told_configs(ident)["timing+margin"]
    assert told.model_error == tuple(bound) and told.delay == rov["told"]["delay"]


@pytest.mark.parametrize("plan", ["straight", "waypoints", "astar"])
def test_filtered_loops_make_no_contact_and_unfiltered_ones_do(tmp_path, plan):
    ident = json.loads(campaign.IDENTIFIED.read_text())
    configs = campaign.told_configs(ident)
    unfiltered_contacts = 0
    for seed in range(4):
        yaml_path, boxes = rover_loop.room(seed, tmp_path)
        mf = rover_loop.MapFilter(yaml_path, configs["timing+margin"])
        e = rover_loop.run(mf, boxes, seed, seconds=15.0, planner=plan)
        assert not e.contact, e
        assert e.min_h >= 0.0, e
        assert e.min_clearance > 0.0, e
        raw = rover_loop.run(mf, boxes, seed, filtered=False, seconds=15.0, planner=plan)
        unfiltered_contacts += raw.contact
    # A* paths keep 5 cm beyond the protected disk: unfiltered they touch
    # less often (the aggressive reference still cuts corners)
    assert unfiltered_contacts >= (1 if plan == "astar" else 3)


def test_astar_paths_are_free_and_no_longer_than_needed():
    m = maps.generated_room(5)
    a = planner.AStar(m, 0.15)
    rng = np.random.default_rng(0)
    found = 0
    for _ in range(30):
        s, g = rng.uniform(0.3, 3.7, 2), rng.uniform(0.3, 3.7, 2)
        if not (a.free(s) and a.free(g)):
            continue
        p = a.path(s, g)
        if p is None:
            continue
        found += 1
        # every path point is in a free inflated cell: 0.15 m from every
        # blocked cell's centre (brute force over the cells)
        blocked = np.array([m.cell_center(r, c) for r, c in zip(*np.nonzero(m.blocked))])
        gaps = np.linalg.norm(p[:, None, :] - blocked[None, :, :], axis=2).min(axis=1)
        assert gaps.min() > 0.15 - 1e-9
        # 8-connected steps of one cell, at least the straight-line length
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert np.all(steps <= np.sqrt(2) * m.resolution + 1e-9)
        assert steps.sum() >= np.linalg.norm(p[-1] - p[0]) - 1e-9
    assert found >= 10
    # a goal inside an obstacle has no path
    r, c = np.argwhere(m.blocked)[len(np.argwhere(m.blocked)) // 2]
    assert a.path(np.array([2.0, 2.0]), np.array(m.cell_center(r, c))) is None


def test_odometry_noise_and_drift_reach_the_filter_not_the_ground_truth(tmp_path):
    # small noise and drift (1 cm of drift over the episode): the filter
    # sees the estimate, contacts and h are MuJoCo's; with the protected
    # disk's 1.5 cm beyond the robot's extent, no contact
    ident = json.loads(campaign.IDENTIFIED.read_text())
    told = campaign.told_configs(ident)["timing+margin"]
    odo = rover_loop.Odometry(noise=(0.002, 0.002, 0.005, 0.002), drift=0.0007, yaw_drift=0.0005)
    for seed in range(3):
        yaml_path, boxes = rover_loop.room(seed, tmp_path)
        mf = rover_loop.MapFilter(yaml_path, told)
        e = rover_loop.run(mf, boxes, seed, seconds=15.0, odometry=odo)
        assert not e.contact, e
    # the estimate differs from the truth as specified
    stream = odo.start(np.random.default_rng(1))
    x = np.array([1.0, 2.0, 0.1, 0.5])
    errs = np.array([stream.measure(x, 10.0) - x for _ in range(2000)])
    assert np.allclose(np.linalg.norm(errs[:, :2].mean(axis=0)), 0.007, atol=5e-4)
    assert np.allclose(errs[:, 2].std(), 0.005, rtol=0.1)
    assert np.allclose(abs(errs[:, 3].mean()), 0.005, atol=5e-4)


def test_the_returns_the_map_does_not_explain_are_the_person(tmp_path):
    # a room and one person in its free space: the returns on the walls are
    # explained by the map and dropped; what is left lies on the person
    yaml_path, boxes = rover_loop.room(2, tmp_path)
    mf = rover_loop.MapFilter(yaml_path, rover_loop.Told())
    m = maps.load(yaml_path)
    cells = np.array([m.cell_center(r, c) for r, c in np.argwhere(m.blocked)])

    def to_cells(p):
        return np.min(np.linalg.norm(cells[None, :, :] - np.atleast_2d(p)[:, None, :], axis=2), axis=1)

    rng = np.random.default_rng(0)
    x0 = rover_loop.random_start(mf, rng, margin=0.05)
    (lo, hi) = mf.world.bounds
    sim = rover.RoverSim(boxes, np.array([x0[0], x0[1], x0[3]]), people=1)
    # a place in the room, clear of the walls, that the LiDAR sees
    for _ in range(1000):
        person = x0[:2] + rng.uniform(-1.5, 1.5, 2)
        if np.any(person < lo) or np.any(person > hi) or to_cells(person)[0] <= rover.PERSON_RADIUS + 0.3:
            continue
        sim.move_person(0, person)
        sim.step(0.002)
        hits = sim.scan(360, 3.5, 0.01, rng)
        if (np.linalg.norm(hits - person, axis=1) <= rover.PERSON_RADIUS + 0.03).sum() >= 5:
            break
    else:
        raise AssertionError("no place for the person in view")
    left = mf.unexplained(hits)
    assert 0 < len(left) < len(hits)
    # what is left lies on the person's cylinder (3 sigma of the noise)
    r = np.linalg.norm(left - person, axis=1)
    assert r.max() <= rover.PERSON_RADIUS + 0.03, r.max()
    # and every return of the person is kept (the person stands clear of
    # the walls by more than the explained distance)
    on_person = np.linalg.norm(hits - person, axis=1) <= rover.PERSON_RADIUS + 0.03
    assert on_person.sum() == len(left)
    # the dropped ones lie on the map's cells
    dropped = hits[~on_person]
    assert to_cells(dropped).max() <= rover_loop.EXPLAINED + 2 * m.resolution


def test_told_the_walkers_speed_the_robot_is_at_rest_when_a_walker_meets_it(tmp_path):
    # rooms with two walkers who cross the robot's path at up to 1.4 m/s and
    # do not look, the A* planner: contacts may happen, but only with the
    # robot at rest (a walker walks on into it); walkers who look: none
    ident = json.loads(campaign.IDENTIFIED.read_text())
    told = campaign.told_configs(ident)["timing+margin+walkers"]
    assert told.fallback == "brake" and told.person_speed == rover_loop.WALKER_SPEED[1]
    # the margin: what a 1.4 m/s walker covers while the robot stops from
    # its top speed (1.2 s at 0.18 m/s^2) and at rest (the latency)
    assert 1.8 < told.walk_margin() < 2.0 and told.walk_margin(0.0) < 0.25
    for seed in range(3):
        yaml_path, boxes = rover_loop.room(seed, tmp_path)
        mf = rover_loop.MapFilter(yaml_path, told)
        for looks in (False, True):
            e = rover_loop.run(mf, boxes, seed, seconds=15.0, planner="astar", people=2, scan=True, looks=looks)
            assert not e.contact or (not looks and e.contact_speed <= campaign.AT_REST), e
            assert e.min_h >= 0.0, e


def _walker_at(mf, robot, looks, seed=0):
    return rover_loop.Walker(mf, np.random.default_rng(seed), robot, looks)


def test_walkers_cross_the_path_ahead_and_those_who_look_halt_before_the_robot(tmp_path):
    yaml_path, _ = rover_loop.room(1, tmp_path)
    mf = rover_loop.MapFilter(yaml_path, rover_loop.Told())
    rng = np.random.default_rng(3)
    crossings = 0
    for k in range(20):
        robot = rover_loop.random_start(mf, rng, margin=0.05)
        w = _walker_at(mf, robot, True, seed=k)
        assert np.linalg.norm(w.pos - robot[:2]) >= 1.5
        assert rover_loop.WALKER_SPEED[0] <= w.speed <= rover_loop.WALKER_SPEED[1]
        start = w.pos.copy()
        w.advance(1e-3, robot)
        leg = w.goal - start
        # every leg stays clear of the map and of the robot where it stands
        assert w._free(start, w.goal, robot) or np.allclose(w.goal, start)
        heading = np.array([np.cos(robot[3]), np.sin(robot[3])])
        # a crossing leg meets the heading line 0.5-2.5 m ahead at 30-150 deg
        cross = leg[0] * heading[1] - leg[1] * heading[0]
        if abs(cross) >= 0.5 * np.linalg.norm(leg) > 0:
            # where the leg meets the line p + s heading
            rel = start - robot[:2]
            s_hit = (rel[0] * leg[1] - rel[1] * leg[0]) / (heading[0] * leg[1] - heading[1] * leg[0])
            if 0.5 - 1e-9 <= s_hit <= 2.5 + 1e-9:
                crossings += 1
    assert crossings >= 10, crossings
    # a walker aimed straight at a robot at rest: the one who looks halts
    # LOOK_GAP short of the protected disk, the other walks into it
    for looks in (True, False):
        robot = rover_loop.random_start(mf, np.random.default_rng(5), margin=0.05)
        w = _walker_at(mf, robot, looks)
        w.pos = robot[:2] + np.array([1.0, 0.0])
        w.goal = robot[:2] - np.array([1.0, 0.0])
        least = np.inf
        for _ in range(2000):
            p = w.advance(0.002, robot)
            least = min(least, np.linalg.norm(p - robot[:2]))
            if w.halted > rover_loop.LOOK_PATIENCE / 2:
                break
        reach = rover.PERSON_RADIUS + rover.ROBOT_RADIUS
        if looks:
            assert reach + rover_loop.LOOK_GAP <= least < reach + rover_loop.LOOK_GAP + w.speed * 0.002
        else:
            assert least < reach


def test_a_walker_on_the_robot_is_the_one_touching_it(tmp_path):
    # the contact's walker is named (the campaign's "seen too late" column
    # asks whether that walker was in view for the robot's stopping time)
    yaml_path, boxes = rover_loop.room(2, tmp_path)
    mf = rover_loop.MapFilter(yaml_path, rover_loop.Told())
    x0 = rover_loop.random_start(mf, np.random.default_rng(0), margin=0.05)
    sim = rover.RoverSim(boxes, np.array([x0[0], x0[1], x0[3]]), people=2)
    sim.move_person(0, x0[:2] + np.array([5.0, 5.0]))
    sim.move_person(1, x0[:2] + np.array([rover.PERSON_RADIUS + 0.05, 0.0]))
    sim.step(0.01)
    assert sim.contact() and sim.people_touching() == [1]
    told = rover_loop.Told(person_speed=1.4)
    assert np.isclose(told.walk_margin(0.1), 1.4 * told.stopping_time(0.1))
