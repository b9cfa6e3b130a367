"""Episode files: one run of a controller written in the documented episode format
(``hclbf-trajectory/1`` with the robot episode's fields, docs/ROBOSUITE.md "Episode files"),
the JSON ``hclbf replay EPISODE --scenario S`` reads and checks.

A user's loop on the reference loop of docs/FILTERS.md ("The robot", R1)::

    ctl = sc.controller(filter="clf-cbf", policy="external")
    ep = hclbf.EpisodeWriter(sc, ctl, recorder={"tool": "my-robot"})
    q = start                                  # the reference: the filter runs on it
    for k in range(n):
        t = k * ctl.dt
        x = robot.measure()                    # measured position (scenario units)
        if ctl.observe(q, t):                  # every goal reached
            break
        out = ctl.step(q, t, nominal=my_policy(x))
        ep.add(out, t=t, p=x, q=q)
        robot.send(out["next"])                # absolute position target
        q = out["next"]
    ep.finish(t=len(ep) * ctl.dt, p=robot.measure(), q=q)
    ep.write("episode.json")
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Optional

FORMAT = "hclbf-trajectory/1"


def _f(key: str, x) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{key} = {x} is not finite: an episode holds finite numbers only")
    return x


def _xy(key: str, a) -> list[float]:
    if len(a) != 2:
        raise ValueError(f"{key} must have 2 components (x, y), got {len(a)}")
    return [_f(key, a[0]), _f(key, a[1])]


class EpisodeWriter:
    """Collects the steps of one run of `controller` on `scenario` and writes them as an
    episode: the scenario's name, hash and path, the controller's filter and policy settings,
    the robot model (``controller.robot``), the period, `recorder` (free-form: what ran the
    loop), one record per step and the final sample.

    `p` is always the measured position (what the checker judges with the robot's body);
    `q` the reference the filter ran on, when it is not `p` (the reference loop: pass it at
    every step or at none)."""

    def __init__(self, scenario, controller, recorder: Optional[dict] = None, scenario_path: Optional[str] = None):
        from . import __version__

        self.dt = float(controller.dt)
        rec = {"tool": "hclbf.EpisodeWriter", "hclbf": __version__}
        rec.update(recorder or {})
        self.head: dict[str, Any] = {
            "format": FORMAT,
            "scenario": scenario.name,
            "scenario_hash": scenario.hash,
            "scenario_path": scenario_path if scenario_path is not None else scenario.path,
            "filter": controller.filter_settings(),
            "policy": controller.policy_settings(),
            "robot": dict(controller.robot),
            "dt": self.dt,
            "recorder": rec,
        }
        self.steps: list[dict] = []
        self.summary: dict[str, Any] = {}
        self._reference: Optional[bool] = None
        self._finished = False

    def __len__(self) -> int:
        """Control steps added (the final sample not counted)."""
        return len(self.steps) - (1 if self._finished else 0)

    def _position(self, t, p, q) -> dict:
        if self._finished:
            raise ValueError("the episode is finished: no sample after the final one")
        has_q = q is not None
        if self._reference is None:
            self._reference = has_q
        elif self._reference != has_q:
            raise ValueError(
                "pass the reference q at every step or at none (step "
                f"{len(self.steps)} {'has' if has_q else 'lacks'} it, the first step did not)"
            )
        rec = {"t": _f("t", t), "p": _xy("p", p)}
        if has_q:
            rec["q"] = _xy("q", q)
        return rec

    def add(self, out: dict, *, t: float, p, q=None, v_policy=None, deviation: Optional[float] = None, **extra) -> dict:
        """One control step: `out` is what ``controller.step`` returned at time `t`, `p` the
        measured position at `t`, `q` the reference the filter ran on (None: it ran on `p`),
        `v_policy` the velocity the scenario's policy saw (None: not recorded), `deviation`
        the largest distance between the arm and the reference path over the interval up to
        the next sample (robots that can measure between samples). `extra` keys (finite
        numbers, lists of them, strings, booleans) are recorded as they are. Returns the
        record."""
        rec = self._position(t, p, q)
        rec.update(
            {
                "target": _xy("next", out["next"]),
                "u_nominal": _xy("nominal", out["nominal"]),
                "u": _xy("command", out["command"]),
                "v": _f("v", out["v"]),
                "intervened": bool(out["intervened"]),
                "status": str(out.get("status_text", out["status"])),
                "halvings": int(out["halvings"]),
                "phase": int(out["phase"]),
                "goal": int(out["goal"]),
            }
        )
        if "saturated" in out:
            rec["saturated"] = bool(out["saturated"])
        if v_policy is not None:
            rec["v_policy"] = _xy("v_policy", v_policy)
        if deviation is not None:
            d = _f("deviation", deviation)
            if d < 0:
                raise ValueError(f"deviation = {d} is a distance, it cannot be negative")
            rec["deviation"] = d
        rec.update(extra)
        self.steps.append(rec)
        return rec

    def finish(self, *, t: float, p, q=None, summary: Optional[dict] = None, **extra) -> dict:
        """The final sample (time, measured position, reference), after the last step; and
        the summary (free-form, for the record)."""
        rec = self._position(t, p, q)
        rec.update(extra)
        self.steps.append(rec)
        self._finished = True
        self.summary = dict(summary or {})
        self.summary.setdefault("steps", len(self.steps) - 1)
        self.summary.setdefault("interventions", sum(1 for s in self.steps[:-1] if s["intervened"]))
        return rec

    @property
    def episode(self) -> dict:
        """The whole file as a dict."""
        return {**self.head, "steps": self.steps, "summary": self.summary}

    def write(self, path: str) -> None:
        """Writes the episode (after `finish`) to `path`, atomically."""
        if not self._finished:
            raise ValueError("call finish(t=..., p=...) with the final sample before write")
        if len(self.steps) < 2:
            raise ValueError("an episode needs at least one step and the final sample")
        write_episode(path, self.episode)


def write_episode(path: str, ep: dict) -> None:
    """One step per line (diffable), floats with Python's round-trip repr (exact in JSON),
    no NaN; written to a temporary file and renamed so a crash never leaves half a file."""
    head = {k: v for k, v in ep.items() if k not in ("steps", "summary")}
    lines = ["{"]
    for k, v in head.items():
        lines.append(f" {json.dumps(k)}: {json.dumps(v, separators=(',', ':'), allow_nan=False)},")
    lines.append(' "steps": [')
    for i, s in enumerate(ep["steps"]):
        sep = "," if i + 1 < len(ep["steps"]) else ""
        lines.append("  " + json.dumps(s, separators=(",", ":"), allow_nan=False) + sep)
    lines.append(" ],")
    lines.append(f' "summary": {json.dumps(ep.get("summary", {}), separators=(",", ":"), allow_nan=False)}')
    lines.append("}")
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "w") as f:
            f.write("\n".join(lines) + "\n")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
