"""Measurements of the scene before any filter runs: where the Panda reaches at z_hold, and how
well OSC tracks absolute targets moving at the speeds our filters command.

    python probe.py reach --z 0.9 [--step 0.1]     # grid of world points: residual error at rest
    python probe.py track --z 0.9                   # straight lines and a corner at fixed speeds
    python probe.py relative --z 0.9                # the recorder's loop: target = measured + u dt

Results print as JSON lines (one per measurement) so docs/ROBOSUITE.md can quote them.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from scene import CONTROL_FREQ, OSC_KP, PandaTable, TableMap


def reach(args):
    env = PandaTable(TableMap(offset=(0.0, 0.0), z_hold=args.z), kp=args.kp)
    xs = np.arange(args.x0, args.x1 + 1e-9, args.step)
    ys = np.arange(args.y0, args.y1 + 1e-9, args.step)
    for x in xs:
        for y in ys:
            env.reset()
            # Go up/down to z_hold first at the home x, y, then across: the path a recording takes.
            home = env.eef()
            env.move_home_to([home[0], home[1], args.z])
            err = env.move_home_to([x, y, args.z], speed=0.1, settle_steps=20, tol=0.001, max_settle=60)
            print(json.dumps({"probe": "reach", "z": args.z, "x": round(float(x), 3), "y": round(float(y), 3),
                              "err": err, "ori_err_deg": math.degrees(env.orientation_error())}), flush=True)


def track(args):
    """Targets moving at constant speed along a line, then turning 90 degrees (the kind of
    command change a filter makes at a boundary); error = |measured - target sent|."""
    env = PandaTable(TableMap(offset=(0.0, 0.0), z_hold=args.z), kp=args.kp)
    print(json.dumps({"probe": "build", "kp": args.kp, "seconds": env.build_seconds}), flush=True)
    dt = 1.0 / CONTROL_FREQ
    for speed in args.speeds:
        env.reset()
        start = np.array([args.sx, args.sy, args.z])
        env.move_home_to(start)
        p = env.eef()
        target = start.copy()
        errs, lag_errs, zerrs = [], [], []
        legs = [np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
        n_leg = int(round(args.length / speed / dt))
        t0 = time.perf_counter()
        steps = 0
        for d in legs:
            for _ in range(n_leg):
                target = target + d * speed * dt
                p = env.step_to(target)
                steps += 1
                errs.append(float(np.linalg.norm(p[:2] - target[:2])))
                zerrs.append(abs(float(p[2] - args.z)))
        ms = (time.perf_counter() - t0) * 1000.0 / steps
        # Settle: hold the last target one second.
        for _ in range(CONTROL_FREQ):
            p = env.step_to(target)
            lag_errs.append(float(np.linalg.norm(p[:2] - target[:2])))
        print(json.dumps({"probe": "track", "kp": args.kp, "z": args.z, "speed": speed, "steps": steps,
                          "max_err": max(errs), "mean_err": float(np.mean(errs)),
                          "rest_err": lag_errs[-1], "max_z_err": max(zerrs),
                          "ori_err_deg": math.degrees(env.orientation_error()), "ms_per_step": ms}), flush=True)


def relative(args):
    """The recorder's loop with a constant command: target = measured + u dt each step.
    ratio = distance moved along u / (|u| * time); err = |measured(k+1) - target(k)|."""
    env = PandaTable(TableMap(offset=(0.0, 0.0), z_hold=args.z), kp=args.kp)
    dt = 1.0 / CONTROL_FREQ
    for speed in args.speeds:
        env.reset()
        env.move_home_to([args.sx, args.sy, args.z])
        u = np.array([speed, 0.0, 0.0])
        p0 = env.eef()
        p = p0
        errs, zerrs = [], []
        n = int(round(args.length / speed / dt))
        t0 = time.perf_counter()
        for _ in range(n):
            target = np.array([p[0] + u[0] * dt, p[1] + u[1] * dt, args.z])
            p = env.step_to(target)
            errs.append(float(np.linalg.norm(p[:2] - target[:2])))
            zerrs.append(abs(float(p[2] - args.z)))
        ms = (time.perf_counter() - t0) * 1000.0 / n
        ratio = float(np.dot(p - p0, u) / (np.dot(u, u) * n * dt))
        print(json.dumps({"probe": "relative", "kp": args.kp, "z": args.z, "speed": speed, "steps": n,
                          "speed_ratio": ratio, "max_err": max(errs), "max_z_err": max(zerrs),
                          "ori_err_deg": math.degrees(env.orientation_error()), "ms_per_step": ms}), flush=True)


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("reach")
    r.add_argument("--z", type=float, default=0.9)
    r.add_argument("--step", type=float, default=0.1)
    r.add_argument("--x0", type=float, default=-0.4)
    r.add_argument("--x1", type=float, default=0.4)
    r.add_argument("--y0", type=float, default=-0.4)
    r.add_argument("--y1", type=float, default=0.4)
    t = sub.add_parser("track")
    t.add_argument("--z", type=float, default=0.9)
    t.add_argument("--speeds", type=float, nargs="+", default=[0.025, 0.05, 0.1, 0.2])
    t.add_argument("--length", type=float, default=0.15)
    t.add_argument("--sx", type=float, default=-0.15)
    t.add_argument("--sy", type=float, default=-0.1)
    rel = sub.add_parser("relative")
    rel.add_argument("--z", type=float, default=0.9)
    rel.add_argument("--speeds", type=float, nargs="+", default=[0.025, 0.05, 0.1])
    rel.add_argument("--length", type=float, default=0.1)
    rel.add_argument("--sx", type=float, default=-0.2)
    rel.add_argument("--sy", type=float, default=-0.1)
    for s in (r, t, rel):
        s.add_argument("--kp", type=float, default=OSC_KP)
    args = ap.parse_args()
    {"reach": reach, "track": track, "relative": relative}[args.cmd](args)


if __name__ == "__main__":
    main()
