"""Record Panda episodes in robosuite with the Rust filter in the loop (through the `hclbf`
bindings), as `hclbf-trajectory/1` files with the recorder's extra fields.

    python record.py [--out tests/robosuite/episodes] [--only tabletop] [--filters paper barrier none]
                     [--policies goal learned] [--policy-path actor.safetensors]

Two sets are recorded by default: the `goal` policy on every scenario under FILTERS, and the
`learned` policy (the shipped SAC actor, or --policy-path) on LEARNED_SCENES under
LEARNED_FILTERS, from the same starts; files are named <scenario>-<filter>-<policy>-<i>.json.

Per control step k (20 Hz, dt = 0.05 s), on the reference loop of docs/FILTERS.md ("The
robot", R1):
  q_k   = the reference the filter runs on: q_0 = the start, q_{k+1} = the successor the filter
          checked at step k (never the measured position),
  p_k   = measured end effector (robot0_eef_pos) mapped to scenario coordinates,
  v_k   = (p_k - p_{k-1}) / dt, the measured velocity (0 at k = 0: the arm is at rest),
          recorded as "v_policy" so a replay can recompute the nominal bit for bit,
  out   = ctl.step(q_k, t_k, v_k): the goal force policy (or the learned actor) at the
          reference with the measured velocity, through the admittance map and the Rust filter
          (or passed through for filter "none"),
  q_{k+1} = out["next"] = q_k + u_k dt, sent as the absolute OSC world target at z = z_hold,
  deviation_k = the largest |arm - reference path| over the 25 physics sub-steps of the period.
Each file records the scenario's robot model (`robot`: radius, speed, tracking), which
`hclbf replay` holds the arm to. The episode ends when every goal is reached by the reference
(`observe`) or at the scenario's horizon; the last step holds only the final samples.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from importlib.metadata import version

import numpy as np

import hclbf
from hclbf import write_episode  # noqa: F401  (the recorder's file writer, tested in test_record.py)
from scene import CONTROL_FREQ, PandaTable
from scenes import SCENES, REPO

# Random starts per scenario (on top of the scenario's own [[start]] points) and their seed.
N_RANDOM = 2
SEED = 6
POLICY = "goal"
FILTERS = ("paper", "barrier", "clf-cbf", "none")
# The learned policy (issue 7): the filters with the sampled-data guarantee and the unfiltered
# runs, on every scenario (its episodes are short: the files stay small, docs/ROBOSUITE.md).
LEARNED = "learned"
LEARNED_FILTERS = ("barrier", "clf-cbf", "none")
LEARNED_SCENES = ("tabletop", "several_goals", "moving_obstacle")
# Height of the repositioning move between episodes, above z_hold: the arm is brought to a
# start over the drawn regions, not through them (it is setup, before t = 0, not evidence).
LIFT = 0.12


def _f(x) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite value {x} in an episode record")
    return x


def _xy(a) -> list[float]:
    return [_f(a[0]), _f(a[1])]


def reposition(env: PandaTable, start_world: np.ndarray) -> float:
    """Up to z_hold + LIFT, across, down to the start; returns the residual error (m)."""
    here = env.eef()
    up = max(here[2], start_world[2] + LIFT)
    env.move_home_to([here[0], here[1], up], settle_steps=0, tol=1.0)
    env.move_home_to([start_world[0], start_world[1], up], settle_steps=0, tol=1.0)
    return env.move_home_to(start_world, speed=0.05, settle_steps=20, tol=5e-4, max_settle=200)


def run_episode(env: PandaTable, sc, ctl, start, seed, scene) -> dict:
    """One episode on the reference loop (docs/FILTERS.md "The robot", R1): the filter runs on
    its own reference q (q_0 = start, q_{k+1} = out["next"]) and the arm is sent q_{k+1} as the
    absolute OSC target; the policy reads the reference and the measured velocity."""
    tmap = env.tmap
    dt = ctl.dt
    if abs(dt - 1.0 / CONTROL_FREQ) > 1e-12:
        raise ValueError(f"{sc.path}: control period {dt} s is not robosuite's 1/{CONTROL_FREQ} s")
    env.reset()
    settle_err = reposition(env, tmap.to_world(start))
    ctl.reset()
    n_max = int(math.floor(sc.horizon / dt + 1e-9))
    h = env.physics_dt
    writer = hclbf.EpisodeWriter(
        sc,
        ctl,
        scenario_path=os.path.relpath(os.path.abspath(sc.path), REPO),
        recorder={
            "tool": "robosuite",
            "robosuite": version("robosuite"),
            "mujoco": version("mujoco"),
            "hclbf": getattr(hclbf, "__version__", None),
            "env": "Lift",
            "robot": "Panda",
            "controller": "OSC_POSITION absolute world",
            "osc": {"kp": env.kp, "damping_ratio": 1.0, "orientation": "held at the reset pose"},
            "control_freq": CONTROL_FREQ,
            "physics_dt": h,
            "loop": "reference (R1): the filter on q, q_0 = start, q_(k+1) = next; the arm sent q_(k+1)",
            "map": tmap.as_json(),
            "velocity": "backward difference of measured positions, 0 at t = 0",
            "deviation": "max over the physics sub-steps of |measured - reference path|, scenario units",
            "seed": seed,
            "start": _xy(start),
            "start_settle_error": _f(settle_err),
        },
    )
    w = env.eef()
    p = tmap.to_scenario(w)
    p_prev = p.copy()
    q = np.array(start, dtype=float)
    dev_all, zerr, ori, speeds = [], [], [], []
    t_wall = time.perf_counter()
    t_ctl = 0.0
    for k in range(n_max):
        t = k * dt
        env.show_regions(t)
        # Goal bookkeeping at the reference first: once every goal is reached the episode
        # ends here, q_k being the final reference (no command is sent from it).
        if ctl.observe(q, t):
            break
        v = (p - p_prev) / dt if k > 0 else np.zeros(2)
        c0 = time.perf_counter()
        out = ctl.step(q, t, v)
        t_ctl += time.perf_counter() - c0
        u = np.asarray(out["command"], dtype=float)
        # The successor the Rust filter checked, q + u dt, is the next reference and the target.
        target = np.asarray(out["next"], dtype=float)
        if np.max(np.abs(target - (q + u * dt))) > 1e-12:
            raise RuntimeError(f"step {k}: filter successor {target} is not q + u dt = {q + u * dt}")
        w_next, subs = env.step_tracked(tmap.to_world(target))
        p_next = tmap.to_scenario(w_next)
        # The reference path q(s) = q + (s / dt)(target - q) against the arm at every sub-step
        # s = i h (i = 0 .. n-1, read after the forward kinematics of that instant), and the
        # measured sample at the end.
        dev = max(
            float(np.linalg.norm(tmap.to_scenario(x) - (q + (i * h / dt) * (target - q)))) for i, x in enumerate(subs)
        )
        dev = max(dev, float(np.linalg.norm(p_next - target)))
        writer.add(out, t=t, p=p, q=q, v_policy=v, deviation=dev, z=_f(w[2]))
        dev_all.append(dev)
        speeds.append(float(np.hypot(*u)))
        zerr.append(abs(float(w_next[2] - tmap.z_hold)))
        ori.append(env.orientation_error())
        p_prev, p, w, q = p, p_next, w_next, target
    steps = len(writer)
    goal_reached = bool(ctl.observe(q, steps * dt))
    wall = time.perf_counter() - t_wall
    track = [float(np.linalg.norm(np.array(s["p"]) - np.array(s["q"]))) for s in writer.steps] + [
        float(np.linalg.norm(p - q))
    ]
    writer.finish(
        t=_f(steps * dt),
        p=p,
        q=q,
        z=_f(w[2]),
        summary={
            "goal_reached": goal_reached,
            # |measured - reference| at the samples and over the sub-steps, scenario units; on
            # the table it is scale times that.
            "max_tracking_error": _f(max(track, default=0.0)),
            "max_deviation": _f(max(dev_all, default=0.0)),
            "max_deviation_world_m": _f(max(dev_all, default=0.0) * tmap.scale),
            "mean_tracking_error": _f(np.mean(track) if track else 0.0),
            "max_speed": _f(max(speeds, default=0.0)),
            "max_z_error": _f(max(zerr, default=0.0)),
            "max_orientation_error_rad": _f(max(ori, default=0.0)),
            "ms_per_step": _f(wall * 1000.0 / max(1, steps)),
            "ms_filter_per_step": _f(t_ctl * 1000.0 / max(1, steps)),
        },
    )
    return writer.episode


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(REPO, "tests", "robosuite", "episodes"))
    ap.add_argument("--only", nargs="*", help="scenario names to record (default: all)")
    ap.add_argument("--filters", nargs="*", help=f"filters (default: {FILTERS} for goal, {LEARNED_FILTERS} for learned)")
    ap.add_argument("--policies", nargs="*", default=[POLICY, LEARNED])
    ap.add_argument("--policy-path", help="the learned actor (.safetensors or .onnx; default the shipped one)")
    ap.add_argument("--random", type=int, default=N_RANDOM)
    ap.add_argument("--seed", type=int, default=SEED)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    index = []
    for scene in SCENES:
        if args.only and scene.name not in args.only:
            continue
        sc = hclbf.Scenario.load(os.path.join(REPO, scene.path))
        starts = [np.asarray(s, dtype=float) for s in sc.starts]
        starts += [np.asarray(s, dtype=float) for s in sc.random_starts(args.random, args.seed)]
        starts += [np.asarray(s, dtype=float) for s in scene.extra_starts]
        env = PandaTable(scene.tmap, regions=sc.regions(), cube_xy=scene.cube_xy)
        print(f"{sc.name}: env built in {env.build_seconds:.2f} s, {len(starts)} starts", flush=True)
        runs = []
        for policy in args.policies:
            if policy == LEARNED and not args.only and scene.name not in LEARNED_SCENES:
                continue
            default = LEARNED_FILTERS if policy == LEARNED else FILTERS
            runs += [(policy, f) for f in (args.filters or default)]
        for policy, filt in runs:
            path = args.policy_path if policy == LEARNED else None
            ctl = sc.controller(filter=filt, policy=policy, policy_path=path)
            for i, start in enumerate(starts):
                n_own, n_rand = len(sc.starts), len(starts) - len(sc.starts) - len(scene.extra_starts)
                seed = args.seed if n_own <= i < n_own + n_rand else None
                ep = run_episode(env, sc, ctl, start, seed, scene)
                name = f"{sc.name}-{filt}-{policy}-{i}.json"
                write_episode(os.path.join(args.out, name), ep)
                s = ep["summary"]
                print(
                    f"  {name}: {s['steps']} steps, goal {s['goal_reached']}, "
                    f"{s['interventions']} interventions, deviation max {s['max_deviation'] * 1000:.2f} mm, "
                    f"speed max {s['max_speed']:.4f}, "
                    f"{s['ms_per_step']:.1f} ms/step",
                    flush=True,
                )
                index.append({"file": name, **s})
        env.env.close()
    return index


if __name__ == "__main__":
    sys.exit(0 if main() is not None else 1)
