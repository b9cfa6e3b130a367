"""Tests of the scene without the filter: the map, the drawn regions, and the OSC loop on a
fixed target trajectory (what the recorder relies on). Run inside .venv-robosuite:

    cd python/robosuite && ../../.venv-robosuite/bin/python -m pytest -q test_scene.py
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from scene import CONTROL_FREQ, TABLE_TOP_Z, PandaTable, TableMap, region_markers

TMAP = TableMap(offset=(-0.05, 0.0), z_hold=0.9, scale=0.5)
REGIONS = [
    {"kind": "keep-out", "box": [-0.1, 0.05, -0.05, 0.15], "interval": [0.0, 30.0]},
    {"kind": "keep-out", "box": [0.0, 0.1, -0.2, -0.1], "interval": [4.0, 12.0]},
    {"kind": "goal", "box": [0.1, 0.15, 0.1, 0.15], "interval": [0.0, 30.0]},
]


@pytest.fixture(scope="module")
def env():
    e = PandaTable(TMAP, regions=REGIONS)
    yield e
    e.env.close()


def test_map_rejects_bad_values():
    for bad in [dict(offset=(0.0, 0.0), z_hold=0.9, scale=0.0), dict(offset=(math.nan, 0.0), z_hold=0.9),
                dict(offset=(0.0, 0.0), z_hold=math.inf)]:
        with pytest.raises(ValueError):
            TableMap(**bad)


def test_map_round_trip_and_height():
    rng = np.random.default_rng(1)
    for p in rng.uniform(-0.5, 0.5, size=(100, 2)):
        w = TMAP.to_world(p)
        assert w[2] == TMAP.z_hold
        # world = offset + scale * scenario (a multiplication by 1/2 is exact, the addition
        # rounds once: error below 1 ulp of 1).
        assert np.allclose(w[:2], np.array(TMAP.offset) + TMAP.scale * p, rtol=0, atol=1e-15)
        assert np.allclose(TMAP.to_scenario(w), p, rtol=0, atol=1e-15)


def test_region_markers_cover_the_boxes():
    ms = region_markers(REGIONS, TMAP)
    assert len(ms) == len(REGIONS)
    for m, r in zip(ms, REGIONS):
        x0, x1, y0, y1 = r["box"]
        cx, cy, cz = m["pos"]
        hx, hy, hz = m["size"]
        assert math.isclose(cx - hx, TMAP.to_world([x0, y0])[0], abs_tol=1e-12)
        assert math.isclose(cx + hx, TMAP.to_world([x1, y1])[0], abs_tol=1e-12)
        assert math.isclose(cy - hy, TMAP.to_world([x0, y0])[1], abs_tol=1e-12)
        assert math.isclose(cy + hy, TMAP.to_world([x1, y1])[1], abs_tol=1e-12)
        assert cz - hz >= TABLE_TOP_Z - 1e-12  # on the table, not in it


def test_markers_are_visual_only_and_follow_their_intervals(env):
    env.reset()
    m = env.env.sim.model
    for mk in env.markers:
        gid = m.geom_name2id(mk["name"] + "_g")
        assert m.geom_contype[gid] == 0 and m.geom_conaffinity[gid] == 0
    gid = m.geom_name2id(env.markers[1]["name"] + "_g")
    for t, shown in [(0.0, False), (3.99, False), (4.0, True), (8.0, True), (12.0, True), (12.01, False)]:
        env.show_regions(t)
        assert (m.geom_rgba[gid][3] > 0) == shown, t


def test_osc_tracks_a_fixed_slow_line_and_holds_orientation(env):
    """A target moving 0.1 m in x at 0.05 m/s: measured error stays under 1 cm while moving
    (the lag of OSC at kp 2000 is about 0.05 s times the speed; at kp 150 it is 0.17 s), under
    2 mm after one second at rest; z stays within 3 mm of z_hold and the orientation within
    1 degree."""
    env.reset()
    start = TMAP.to_world([-0.2, -0.1])
    env.move_home_to(start)
    dt = 1.0 / CONTROL_FREQ
    target = start.copy()
    worst, worst_z = 0.0, 0.0
    for _ in range(int(round(0.1 / 0.05 / dt))):
        target = target + np.array([0.05 * dt, 0.0, 0.0])
        p = env.step_to(target)
        worst = max(worst, float(np.linalg.norm(p[:2] - target[:2])))
        worst_z = max(worst_z, abs(p[2] - TMAP.z_hold))
    assert worst < 0.01
    for _ in range(CONTROL_FREQ):
        p = env.step_to(target)
    assert np.linalg.norm(p[:2] - target[:2]) < 0.002
    assert worst_z < 0.003
    assert math.degrees(env.orientation_error()) < 1.0


def test_relative_targets_move_the_arm_where_the_recorder_expects(env):
    """The recorder's loop: target = measured + u dt with a constant u. The arm moves in the
    direction of u, at a speed below |u| (each step asks for u dt from where the arm is): at
    kp 2000 about 0.7 |u|, so at least half of the commanded distance is covered."""
    env.reset()
    env.move_home_to(TMAP.to_world([-0.3, 0.3]))
    u = np.array([0.0, -0.08])
    dt = 1.0 / CONTROL_FREQ
    p0 = TMAP.to_scenario(env.eef())
    p = p0
    for _ in range(60):
        p = TMAP.to_scenario(env.step_to(TMAP.to_world(p + u * dt)))
    d = p - p0
    assert d[1] < -0.5 * 0.08 * 60 * dt  # at least half the commanded distance
    assert d[1] > -0.08 * 60 * dt * 1.05  # never much more than commanded
    assert abs(d[0]) < 0.01
