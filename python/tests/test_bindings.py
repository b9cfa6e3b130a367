"""Tests of the hclbf Python bindings against the Rust library and hand-computed values.

The step-for-step comparison runs the `hclbf` binary (built by `cargo test --release`, or
named by $HCLBF_BIN) and compares every recorded step bit for bit: JSON floats written by
serde_json round-trip exactly, so equality, not a tolerance, is the right check.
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


@pytest.fixture(scope="module")
def tabletop():
    return hclbf.Scenario.load(str(EXAMPLES / "tabletop.toml"))


def test_version_is_the_package_version():
    """`__version__` is pyproject.toml's version (recorded episodes store it)."""
    pyproject = (pathlib.Path(__file__).parents[1] / "pyproject.toml").read_text()
    declared = next(
        line.split("=", 1)[1].strip().strip('"')
        for line in pyproject.splitlines()
        if line.startswith("version")
    )
    assert hclbf.__version__ == declared


def test_scenario_load(tabletop):
    sc = tabletop
    assert sc.name == "tabletop"
    assert sc.workspace == ((-0.4, 0.4), (-0.4, 0.4))
    assert sc.cell == pytest.approx(0.01)
    assert "F[0,30]" in sc.formula
    assert sc.starts.shape == (4, 2)
    assert sc.starts[0].tolist() == [-0.30, -0.30]
    assert sc.horizon == 30.0
    # FNV-1a 64 of the file text, computed here independently.
    h = 0xCBF29CE484222325
    for b in (EXAMPLES / "tabletop.toml").read_bytes():
        h = ((h ^ b) * 0x100000001B3) % (1 << 64)
    assert sc.hash == f"{h:016x}"
    regions = sc.regions()
    kinds = sorted(r["kind"] for r in regions)
    assert kinds == ["goal", "keep-out", "keep-out", "keep-out"]
    goal = next(r for r in regions if r["kind"] == "goal")
    assert goal["box"] == pytest.approx([0.20, 0.30, 0.20, 0.30])
    assert goal["interval"] == [0.0, 30.0]
    out = [r["box"] for r in regions if r["kind"] == "keep-out"]
    assert [-0.10, 0.05, -0.05, 0.15] in [pytest.approx(b) for b in out] or any(
        b == pytest.approx([-0.10, 0.05, -0.05, 0.15]) for b in out
    )


def test_scenario_errors(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        hclbf.Scenario.load(str(tmp_path / "missing.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[workspace]\nx = [0, 1]\ny = [0, 1]\ncell = 0.1\n[spec]\nformula = "F[0,1](x >= "\n')
    with pytest.raises(ValueError) as e:
        hclbf.Scenario.load(str(bad))
    assert "bad.toml" in str(e.value)
    with pytest.raises(ValueError, match="filter kind `fancy`"):
        hclbf.Scenario.load(str(EXAMPLES / "tabletop.toml")).controller(filter="fancy")


def test_random_starts_are_free_and_seeded(tabletop):
    a = tabletop.random_starts(20, 7)
    b = tabletop.random_starts(20, 7)
    assert a.shape == (20, 2)
    assert np.array_equal(a, b)
    ctl = tabletop.controller(filter="barrier")
    level = ctl.filter_settings()["levels"][0]
    for p in a:
        assert ctl.value(p, 0.0) <= level
        for r in tabletop.regions():
            if r["kind"] == "keep-out":
                x0, x1, y0, y1 = r["box"]
                assert not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1)


def simulate_file(tmp_path, scenario, filt, policy, start, extra=()):
    out = tmp_path / f"{filt}-{policy}.json"
    r = subprocess.run(
        [str(BIN), "simulate", str(scenario), "--filter", filt, "--policy", policy,
         f"--start={float(start[0])!r},{float(start[1])!r}", "--out", str(out), *extra],
        check=False, capture_output=True, text=True,
    )
    # 0: safe, 1: the checker found an unsafe entry (expected for `none`); 2 is an error.
    assert r.returncode in (0, 1), r.stderr
    return json.loads(out.read_text())


@pytest.mark.parametrize(
    "scenario,filt,policy",
    [
        ("tabletop", "barrier", "goal"),
        ("tabletop", "paper", "goal"),
        ("tabletop", "none", "goal"),
        ("tabletop", "clf-cbf", "adversarial"),
        ("moving_obstacle", "barrier", "goal"),
        ("several_goals", "barrier", "goal"),
        # The learned actor (the shipped one, embedded in the library) at its training α.
        ("tabletop", "barrier", "learned"),
        ("tabletop", "clf-cbf", "learned"),
        ("tabletop", "none", "learned"),
        ("moving_obstacle", "barrier", "learned"),
        ("several_goals", "clf-cbf", "learned"),
    ],
)
def test_step_equals_rust_simulate(tmp_path, scenario, filt, policy):
    check_step_equals_simulate(tmp_path, scenario, filt, policy)


def check_step_equals_simulate(tmp_path, scenario, filt, policy, policy_path=None):
    if not BIN.exists():
        pytest.fail(f"{BIN} missing: run `cargo build --release` (or set HCLBF_BIN)")
    path = EXAMPLES / f"{scenario}.toml"
    sc = hclbf.Scenario.load(str(path))
    start = sc.starts[0]
    extra = ("--policy-path", str(policy_path)) if policy_path else ()
    rec = simulate_file(tmp_path, path, filt, policy, start, extra)
    ctl = sc.controller(filter=filt, policy=policy, policy_path=policy_path)
    assert ctl.dt == rec["filter"]["dt"]
    if policy == "learned":
        # The same actor and admittance as the CLI recorded (its serialized [policy]).
        ps = ctl.policy_settings()
        assert ps["learned"] == rec["policy"]["learned"]
        assert ps["alpha"] == rec["policy"]["learned"]["actor"]["spec"]["alpha"]
    p = np.array(start)
    steps = rec["steps"]
    assert len(steps) > 10
    for k, s in enumerate(steps[:-1]):
        t = k * ctl.dt
        assert s["t"] == t
        assert p.tolist() == s["p"], f"step {k}"
        out = ctl.step(p, t)
        assert out["nominal"].tolist() == s["u_nominal"], f"step {k}"
        assert out["command"].tolist() == s["u"], f"step {k}"
        assert out["v"] == s["v"], f"step {k}"
        assert out["status_text"] == s["status"], f"step {k}"
        assert out["status"] == s["status"].split(":")[0].split(",")[0], f"step {k}"
        assert out["intervened"] == s["intervened"], f"step {k}"
        p = out["next"]
    assert p.tolist() == steps[-1]["p"]
    if rec["summary"]["summary"]["goal_reached"]:
        assert ctl.observe(p, len(steps[:-1]) * ctl.dt)


def fnv1a(data: bytes) -> str:
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) % (1 << 64)
    return f"{h:016x}"


def test_learned_policy_from_a_file_equals_rust_simulate(tmp_path):
    # An actor given by path (here a copy of the shipped file) runs the same network as
    # `hclbf simulate --policy-path`, and the record names it by the hash of its bytes.
    actor = tmp_path / "copy.safetensors"
    actor.write_bytes((ROOT / "policies" / "cube_sac.safetensors").read_bytes())
    check_step_equals_simulate(tmp_path, "several_goals", "barrier", "learned", actor)
    sc = hclbf.Scenario.load(str(EXAMPLES / "tabletop.toml"))
    ctl = sc.controller(filter="none", policy_path=str(actor))  # implies policy="learned"
    ps = ctl.policy_settings()
    assert ps["kind"] == "learned"
    assert ps["learned"]["actor"]["source"] == str(actor)
    assert ps["learned"]["actor"]["hash"] == fnv1a(actor.read_bytes())
    shipped = sc.controller(filter="none", policy="learned").policy_settings()
    assert shipped["learned"]["actor"]["source"] == "policies/cube_sac.safetensors"
    assert shipped["learned"]["actor"]["hash"] == ps["learned"]["actor"]["hash"]
    # `admittance` overrides the training α, as `[policy] admittance` does.
    assert sc.controller(policy="learned", admittance=0.2).policy_settings()["alpha"] == 0.2
    assert sc.controller(policy="goal").policy_settings()["alpha"] == 0.1


def test_learned_policy_errors(tmp_path, tabletop):
    with pytest.raises(ValueError, match="give an hclbf actor"):
        tabletop.controller(policy_path=str(tmp_path / "actor.pt"))
    with pytest.raises(ValueError, match="but policy is `goal`"):
        tabletop.controller(policy="goal", policy_path=str(tmp_path / "a.safetensors"))
    with pytest.raises(ValueError, match="missing.safetensors"):
        tabletop.controller(policy_path=str(tmp_path / "missing.safetensors"))
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a safetensors file")
    with pytest.raises(ValueError, match="bad.safetensors"):
        tabletop.controller(policy="learned", policy_path=str(bad))
    with pytest.raises(ValueError, match="one of goal, .*learned"):
        tabletop.controller(policy="sac")
    # A scenario whose [policy] path is missing fails at load, naming the file.
    text = (EXAMPLES / "tabletop.toml").read_text()
    assert "\n[policy]\n" in text
    text = text.replace("\n[policy]\n", '\n[policy]\nkind = "learned"\npath = "nope.safetensors"\n')
    sc = tmp_path / "s.toml"
    sc.write_text(text)
    with pytest.raises(ValueError, match="nope.safetensors"):
        hclbf.Scenario.load(str(sc))


def test_reset_replays_the_same_steps(tabletop):
    ctl = tabletop.controller(filter="barrier")
    def run():
        p, outs = np.array(tabletop.starts[1]), []
        for k in range(40):
            o = ctl.step(p, k * ctl.dt)
            outs.append(o["command"].tolist())
            p = o["next"]
        return outs
    a = run()
    ctl.reset()
    assert run() == a


def test_filter_never_returns_nan(tabletop):
    rng = np.random.default_rng(3)
    (x0, x1), (y0, y1) = tabletop.workspace
    for kind in ["barrier", "paper", "clf-cbf"]:
        ctl = tabletop.controller(filter=kind)
        # clf-cbf bounds each axis by u_max; every filter bounds the speed by the robot's.
        u_max = ctl.filter_settings()["u_max"] if kind == "clf-cbf" else math.inf
        speed = ctl.robot["speed"]
        for _ in range(300):
            # Positions inside, on the edge of and outside the workspace; huge commands.
            p = rng.uniform([x0 - 0.2, y0 - 0.2], [x1 + 0.2, y1 + 0.2])
            u = rng.normal(0.0, 1.0, 2) * 10.0 ** rng.uniform(-6, 6)
            out = ctl.filter(p, u, rng.uniform(0, 30))
            cmd, status = out["command"], out["status"]
            assert np.all(np.isfinite(cmd)), (kind, p, u, status)
            assert np.all(np.abs(cmd) <= u_max * (1 + 1e-9)), (kind, p, u, cmd, status)
            assert math.hypot(*cmd) <= speed, (kind, p, u, cmd, status)
            assert isinstance(status, hclbf.Status) and out["status_text"]
            assert isinstance(out["saturated"], bool)
            assert math.isfinite(ctl.value(p, 0.0))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nonfinite_inputs_are_value_errors(tabletop, bad):
    ctl = tabletop.controller(filter="barrier")
    with pytest.raises(ValueError, match="not a finite point"):
        ctl.step(np.array([bad, 0.0]), 0.0)
    with pytest.raises(ValueError, match="not a finite point"):
        ctl.filter([0.0, 0.0], [0.1, bad], 0.0)
    with pytest.raises(ValueError, match="not a finite time"):
        ctl.step([0.0, 0.0], bad)
    with pytest.raises(ValueError, match="not a finite point"):
        ctl.value([0.0, bad], 0.0)
    with pytest.raises(ValueError, match="not finite"):
        hclbf.robustness("G[0,1](x >= 0)", {"x": np.array([0.0, bad])}, 0.5)
    with pytest.raises(ValueError, match="not finite"):
        tabletop.controller(filter="barrier", u_max=bad)
    with pytest.raises(ValueError, match="2 components"):
        ctl.step([0.0, 0.0, 0.0], 0.0)


def test_overrides_and_settings(tabletop):
    ctl = tabletop.controller(filter="paper", policy="goal", dt=0.02, k=5.0)
    fs, ps = ctl.filter_settings(), ctl.policy_settings()
    assert fs["kind"] == "paper" and fs["dt"] == 0.02 and ctl.dt == 0.02
    assert ps["kind"] == "goal" and ps["k"] == 5.0
    with pytest.raises(ValueError, match="unknown setting `speed`"):
        tabletop.controller(speed=1.0)
    with pytest.raises(ValueError):
        tabletop.controller(dt=-1.0)
    with pytest.raises(ValueError):
        tabletop.controller(filter="barrier", level=2.0)  # above c* <= 1


def test_robustness_hand_computed():
    x = np.array([1.0, 0.7, 0.9, 0.2, 0.6])
    # G[0,0.2](x >= 0.5) at t = 0: min(x0, x1, x2) - 0.5 = 0.2; at t = 0.1: min(.7,.9,.2) - .5.
    r = hclbf.robustness("G[0,0.2](x >= 0.5)", {"x": x}, 0.1)
    assert r[0] == pytest.approx(0.2, abs=1e-12)
    assert r[1] == pytest.approx(-0.3, abs=1e-12)
    # F[0,0.3](x <= 0.3 & y >= 0): max over k <= 3 of min(0.3 - x_k, y_k).
    y = np.array([-1.0, 1.0, 1.0, 0.05, 1.0])
    r = hclbf.robustness("F[0,0.3](x <= 0.3 & y >= 0)", {"x": x, "y": y}, 0.1)
    expect = max(min(0.3 - x[k], y[k]) for k in range(4))
    assert r[0] == pytest.approx(expect, abs=1e-12)
    assert r.shape == (5,)
    with pytest.raises(ValueError):
        hclbf.robustness("G[0,1](x >= ", {"x": x}, 0.1)
    with pytest.raises(ValueError):
        hclbf.robustness("G[0,1](z >= 0)", {"x": x}, 0.1)
    with pytest.raises(ValueError):
        hclbf.robustness("G[0,1](x >= 0)", {"x": x}, 0.0)
