"""A user's own loop: the filter on an external nominal (`policy="external"`,
`step(p, t, nominal=u)`), the record `step` and `filter` return, and the episode writer whose
files `hclbf replay` checks (the filter and the loop, not the policy).
"""

import json
import math
import os
import pathlib
import subprocess

import numpy as np
import pytest

import hclbf

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
BIN = pathlib.Path(os.environ.get("HCLBF_BIN", ROOT / "target" / "release" / "hclbf"))
STEP_KEYS = {"nominal", "command", "next", "goal_point", "status", "status_text", "intervened",
             "halvings", "saturated", "v", "phase", "goal", "done"}


@pytest.fixture(scope="module")
def tabletop():
    return hclbf.Scenario.load(str(EXAMPLES / "tabletop.toml"))


@pytest.fixture(scope="module")
def moving():
    return hclbf.Scenario.load(str(EXAMPLES / "moving_obstacle.toml"))


def same(a, b):
    return np.asarray(a).tolist() == np.asarray(b).tolist()


@pytest.mark.parametrize("filt", ["barrier", "clf-cbf", "paper", "none"])
def test_external_nominal_is_the_loop_of_the_scenario_policy(tabletop, filt):
    """Fed the goal policy's own nominals, the external loop decides exactly what the goal
    policy's loop decides, step for step (command, successor, phase, goal, status, V, done)."""
    own = tabletop.controller(filter=filt, policy="goal")
    ext = tabletop.controller(filter=filt, policy="external")
    assert ext.policy_settings()["kind"] == "external"
    p = np.array(tabletop.starts[0])
    for k in range(200):
        t = k * own.dt
        a = own.step(p, t)
        b = ext.step(p, t, nominal=a["nominal"])
        assert set(a) == STEP_KEYS and set(b) == STEP_KEYS
        for key in STEP_KEYS:
            assert same(a[key], b[key]), (k, key, a[key], b[key])
        assert isinstance(b["status"], hclbf.Status)
        p = a["next"]
        if a["done"]:
            break


def test_status_is_an_enum_with_the_text_beside_it(moving):
    ctl = moving.controller(filter="barrier", policy="external")
    seen = set()
    # A start inside the box that appears at t = 4 (lookahead 2.5 s) and a nominal that
    # waits there: the barrier keeps it (accepted) until the box enters the field at 1.5 s,
    # then the loop escapes.
    q = np.array([0.02, 0.0])
    for k in range(100):
        out = ctl.step(q, k * ctl.dt, nominal=[0.0, 0.0])
        seen.add(out["status"])
        assert out["status"] == out["status_text"].split(":")[0].split(",")[0]
        assert str(out["status"]) == out["status"].value
        q = out["next"]
    assert {hclbf.Status.ACCEPTED, hclbf.Status.ESCAPING} <= seen, seen
    assert json.dumps(hclbf.Status.ACCEPTED) == '"accepted"'


def test_speed_bound_and_saturation_flag(tabletop):
    ctl = tabletop.controller(filter="barrier", policy="external")
    speed = ctl.robot["speed"]
    assert ctl.robot == tabletop.robot
    # A nominal far above the speed bound is scaled onto it.
    out = ctl.step([0.3, -0.1], 0.0, nominal=[5.0, 0.0])
    assert out["saturated"] and math.hypot(*out["command"]) <= speed
    slow = ctl.filter([0.24, 0.24], [0.01, 0.0], 0.05)  # in the goal: V = 0
    assert not slow["saturated"] and same(slow["command"], [0.01, 0.0])
    assert slow["status"] is hclbf.Status.ACCEPTED


def test_filter_returns_the_step_record_without_advancing(tabletop):
    ctl = tabletop.controller(filter="clf-cbf", policy="external")
    f = ctl.filter([-0.3, -0.3], [0.1, 0.1], 0.0)
    assert set(f) == STEP_KEYS - {"goal_point", "done"}
    s = ctl.step([-0.3, -0.3], 0.0, nominal=[0.1, 0.1])
    for key in set(f):
        assert same(f[key], s[key]), key


def test_nominal_is_required_exactly_for_external(tabletop):
    ext = tabletop.controller(filter="barrier", policy="external")
    with pytest.raises(ValueError, match=r"nominal=u"):
        ext.step([0.0, 0.3], 0.0)
    own = tabletop.controller(filter="barrier", policy="goal")
    with pytest.raises(ValueError, match='policy="external"'):
        own.step([0.0, 0.3], 0.0, nominal=[0.0, 0.0])
    with pytest.raises(ValueError, match="not a finite point"):
        ext.step([0.0, 0.3], 0.0, nominal=[math.nan, 0.0])


def my_policy(x, goal=(0.25, 0.25), gain=1.0):
    """A user's policy, blind to obstacles: straight at the goal."""
    return gain * (np.asarray(goal) - x)


def run_user_loop(sc, filt, start, steps, lag=0.7, recorder=None):
    """The reference loop of docs/FILTERS.md (R1) with a toy arm that covers `lag` of the
    way to its target each period; the policy reads the measured position."""
    ctl = sc.controller(filter=filt, policy="external")
    ep = hclbf.EpisodeWriter(sc, ctl, recorder=recorder or {"tool": "pytest toy arm", "lag": lag})
    q = np.array(start, dtype=float)
    x = q.copy()
    for k in range(steps):
        t = k * ctl.dt
        if ctl.observe(q, t):
            break
        out = ctl.step(q, t, nominal=my_policy(x))
        x_next = x + lag * (out["next"] - x)
        # The largest distance to the reference path over the interval (both ends linear).
        dev = max(np.linalg.norm((x + s * (x_next - x)) - (q + s * (out["next"] - q))) for s in np.linspace(0, 1, 11))
        ep.add(out, t=t, p=x, q=q, deviation=dev)
        q, x = out["next"], x_next
    ep.finish(t=len(ep) * ctl.dt, p=x, q=q)
    return ep


def replay(path, scenario):
    if not BIN.exists():
        pytest.fail(f"{BIN} missing: run `cargo build --release` (or set HCLBF_BIN)")
    r = subprocess.run([str(BIN), "replay", str(path), "--scenario", str(scenario), "--json"],
                       capture_output=True, text=True)
    assert r.returncode in (0, 1), r.stderr
    return r.returncode, json.loads(r.stdout)


@pytest.mark.parametrize("filt", ["barrier", "clf-cbf"])
def test_episode_of_an_external_policy_replays(tmp_path, tabletop, filt):
    ep = run_user_loop(tabletop, filt, [-0.3, -0.3], 400)
    path = tmp_path / "ep.json"
    ep.write(str(path))
    data = json.loads(path.read_text())
    assert data["format"] == "hclbf-trajectory/1"
    assert data["robot"] == tabletop.robot and data["policy"]["kind"] == "external"
    assert all("q" in s for s in data["steps"])
    code, rep = replay(path, EXAMPLES / "tabletop.toml")
    assert code == 0 and rep["ok"], rep
    assert rep["unsafe_entries"] == []
    assert rep["commands"]["mismatches"] == 0 and rep["commands"]["max_error"] == 0.0
    loop = rep["closed_loop"]
    assert loop["policy_checked"] is False
    assert (loop["phase_mismatches"], loop["goal_mismatches"], loop["next_mismatches"]) == (0, 0, 0)
    robot = rep["robot"]
    assert robot["judged"] and robot["reference_loop"] and robot["problems"] == []
    assert robot["max_speed"] <= tabletop.robot["speed"]


def test_replay_fails_a_tampered_command_and_a_too_optimistic_model(tmp_path, tabletop):
    ep = run_user_loop(tabletop, "clf-cbf", [-0.3, -0.3], 120)
    d = ep.episode
    # A command that is not the filter's.
    bad = json.loads(json.dumps(d))
    bad["steps"][30]["u"][0] += 1e-6
    p1 = tmp_path / "cmd.json"
    hclbf.write_episode(str(p1), bad)
    code, rep = replay(p1, EXAMPLES / "tabletop.toml")
    assert code == 1 and rep["commands"]["first_mismatch"] == 30
    # An arm that strays 2 mm farther from its reference at one sample than the model's
    # tracking bound: the model is too optimistic for it, and the replay says where and by
    # how much.
    far = json.loads(json.dumps(d))
    off = tabletop.robot["tracking"] + 0.002
    far["steps"][41]["p"] = [far["steps"][41]["q"][0] + off, far["steps"][41]["q"][1]]
    p2 = tmp_path / "far.json"
    hclbf.write_episode(str(p2), far)
    code, rep = replay(p2, EXAMPLES / "tabletop.toml")
    assert code == 1 and not rep["ok"]
    e = rep["robot"]["first_tracking_excess"]
    assert e["step"] == 41 and e["value"] == pytest.approx(off, abs=1e-9)
    assert e["bound"] == tabletop.robot["tracking"]
    assert any("step 41" in m and "tracking bound" in m for m in rep["robot"]["problems"])
    # A reference that is not the filter's successor (R1 broken).
    jump = json.loads(json.dumps(d))
    jump["steps"][50]["q"][1] += 1e-3
    p3 = tmp_path / "jump.json"
    hclbf.write_episode(str(p3), jump)
    code, rep = replay(p3, EXAMPLES / "tabletop.toml")
    assert code == 1 and rep["robot"]["reference_breaks"] >= 1


def test_episode_writer_refuses_what_replay_could_not_read(tabletop):
    ctl = tabletop.controller(filter="barrier", policy="external")
    ep = hclbf.EpisodeWriter(tabletop, ctl)
    out = ctl.step([-0.3, -0.3], 0.0, nominal=[0.05, 0.0])
    with pytest.raises(ValueError, match="finish"):
        ep.write("/nonexistent/never.json")
    ep.add(out, t=0.0, p=[-0.3, -0.3], q=[-0.3, -0.3])
    out = ctl.step(out["next"], ctl.dt, nominal=[0.05, 0.0])
    with pytest.raises(ValueError, match="at every step or at none"):
        ep.add(out, t=ctl.dt, p=out["next"])
    with pytest.raises(ValueError, match="not finite"):
        ep.add(out, t=ctl.dt, p=[math.inf, 0.0], q=[0.0, 0.0])
    with pytest.raises(ValueError, match="negative"):
        ep.add(out, t=ctl.dt, p=[0.0, 0.0], q=[0.0, 0.0], deviation=-1.0)
    ep.finish(t=ctl.dt, p=[-0.2975, -0.3], q=out["next"] * 0 + [-0.2975, -0.3])
    with pytest.raises(ValueError, match="finished"):
        ep.add(out, t=ctl.dt, p=[0.0, 0.0], q=[0.0, 0.0])
