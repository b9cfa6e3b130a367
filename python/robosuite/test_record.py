"""Tests of the recorder's file writing and of a short recorded episode against the bindings.

    cd python/robosuite && ../../.venv-robosuite/bin/python -m pytest -q test_record.py
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

import hclbf
from record import run_episode, write_episode
from scene import PandaTable
from scenes import REPO, SCENES


def test_write_episode_round_trips_floats_and_leaves_no_temporary(tmp_path):
    rng = np.random.default_rng(3)
    steps = [{"t": float(k) * 0.05, "p": [float(x) for x in rng.normal(size=2)]} for k in range(50)]
    ep = {"format": "hclbf-trajectory/1", "scenario": "s", "steps": steps, "summary": {"x": 1e-300}}
    path = str(tmp_path / "e.json")
    write_episode(path, ep)
    assert json.load(open(path)) == ep  # exact: json writes repr, the shortest round-trip form
    assert os.listdir(tmp_path) == ["e.json"]


def test_write_episode_refuses_nan(tmp_path):
    ep = {"format": "hclbf-trajectory/1", "scenario": "s", "steps": [{"t": 0.0, "p": [math.nan, 0.0]}],
          "summary": {}}
    with pytest.raises(ValueError):
        write_episode(str(tmp_path / "e.json"), ep)
    assert os.listdir(tmp_path) == []


@pytest.fixture(scope="module")
def tabletop():
    scene = next(s for s in SCENES if s.name == "tabletop")
    sc = hclbf.Scenario.load(os.path.join(REPO, scene.path))
    env = PandaTable(scene.tmap, regions=sc.regions(), cube_xy=scene.cube_xy)
    yield scene, sc, env
    env.env.close()


@pytest.mark.parametrize("policy", ["goal", "learned"])
def test_recorded_commands_are_the_rust_filters(tabletop, policy):
    """An episode of the barrier filter on the reference loop: each recorded command is what
    the filter alone (`ctl.filter`, the same Rust code without the loop) returns on the
    recorded reference and nominal, each target is q + u dt and the next reference; the arm's
    deviation from the reference is recorded and within the robot model's tracking bound;
    the unfiltered episode's command is its nominal. For `learned` the record names the
    shipped actor by the hash of its bytes."""
    scene, sc, env = tabletop
    ctl = sc.controller(filter="barrier", policy=policy)
    ep = run_episode(env, sc, ctl, sc.starts[0], None, scene)
    check = sc.controller(filter="barrier", policy=policy)
    again = sc.controller(filter="barrier", policy=policy)
    steps = ep["steps"][:-1]
    assert len(steps) > 10
    assert ep["policy"]["kind"] == policy
    assert ep["robot"] == sc.robot
    assert ep["steps"][0]["q"] == [float(x) for x in sc.starts[0]]
    if policy == "learned":
        shipped = open(os.path.join(REPO, "policies", "cube_sac.safetensors"), "rb").read()
        h = 0xCBF29CE484222325
        for b in shipped:
            h = ((h ^ b) * 0x100000001B3) % (1 << 64)
        assert ep["policy"]["learned"]["actor"]["hash"] == f"{h:016x}"
    for k, s in enumerate(steps):
        assert s["t"] == k * ep["dt"]
        f = check.filter(np.array(s["q"]), np.array(s["u_nominal"]), s["t"])
        assert np.array_equal(f["command"], np.array(s["u"])), s
        assert f["status_text"] == s["status"]
        # The whole step again from the file alone: reference, time and v_policy.
        out = again.step(np.array(s["q"]), s["t"], np.array(s["v_policy"]))
        assert np.array_equal(out["nominal"], np.array(s["u_nominal"])), s
        assert np.array_equal(out["command"], np.array(s["u"])), s
        assert (out["phase"], out["goal"]) == (s["phase"], s["goal"])
        if k > 0:
            prev = steps[k - 1]
            v = (np.array(s["p"]) - np.array(prev["p"])) / ep["dt"]
            assert np.array_equal(v, np.array(s["v_policy"]))
        assert s["target"] == ep["steps"][k + 1]["q"], "R1: the next reference is the target"
        assert np.allclose(s["target"], np.array(s["q"]) + np.array(s["u"]) * ep["dt"], rtol=0, atol=1e-15)
        assert math.hypot(*s["u"]) <= sc.robot["speed"]
        assert 0.0 <= s["deviation"] <= sc.robot["tracking"], (k, s["deviation"])
    assert ep["scenario_hash"] == sc.hash
    assert ep["recorder"]["map"] == scene.tmap.as_json()
    free = sc.controller(filter="none", policy=policy)
    ep0 = run_episode(env, sc, free, sc.starts[0], None, scene)
    assert all(s["u"] == s["u_nominal"] for s in ep0["steps"][:-1])
