"""The robosuite scene of the recorder: a Panda at a table, OSC position control with absolute
world-frame targets, the scenario's regions drawn on the table as visual boxes.

Nothing here knows about the filter: this module builds the environment, maps scenario
coordinates onto the table (`TableMap`) and moves the end effector to absolute targets.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

import robosuite as suite
from robosuite.controllers import (
    load_composite_controller_config,
    load_part_controller_config,
)
from robosuite.environments.manipulation.lift import Lift
from robosuite.utils.placement_samplers import UniformRandomSampler

CONTROL_FREQ = 20
# OSC stiffness. robosuite's default kp = 150 (critically damped) moves the arm only about a
# fifth of the way to a target one control period ahead before the next target comes, so the
# recorder's loop (target = measured + u dt) would run at ~0.2 |u| and miss the scenarios'
# deadlines; kp = 2000 (still critically damped, stable at the 500 Hz physics step) moves it
# ~0.7 |u|. Both are measured by probe.py and quoted in docs/ROBOSUITE.md.
OSC_KP = 2000.0
TABLE_TOP_Z = 0.8  # robosuite's Lift table: offset z 0.8, the top surface
# Heights of the drawn regions: thin slabs on the table top so they never hide the arm.
REGION_HEIGHT = 0.004
# Colours (RGBA): keep-out red, keep-in outline blue, goal green, trajectory yellow.
RGBA = {
    "keep-out": (0.85, 0.1, 0.1, 0.6),
    "keep-in": (0.1, 0.3, 0.9, 0.15),
    "goal": (0.1, 0.8, 0.2, 0.6),
}


@dataclass(frozen=True)
class TableMap:
    """world (x, y) = offset + scale * scenario (x, y); the end effector is held at height
    `z_hold` (world). A scale below 1 is needed because the example scenarios' 0.8 m squares
    are larger than what a Panda reaches at table height (docs/ROBOSUITE.md, "The map")."""

    offset: tuple[float, float]
    z_hold: float
    scale: float = 1.0

    def __post_init__(self):
        vals = [*self.offset, self.z_hold, self.scale]
        if not all(math.isfinite(v) for v in vals) or self.scale <= 0:
            raise ValueError(f"TableMap needs finite offset and z_hold and a scale > 0, got {vals}")

    def to_world(self, p) -> np.ndarray:
        return np.array(
            [self.offset[0] + self.scale * p[0], self.offset[1] + self.scale * p[1], self.z_hold], dtype=float
        )

    def to_scenario(self, w) -> np.ndarray:
        return np.array([(w[0] - self.offset[0]) / self.scale, (w[1] - self.offset[1]) / self.scale], dtype=float)

    def as_json(self) -> dict:
        return {
            "offset": [float(self.offset[0]), float(self.offset[1])],
            "scale": float(self.scale),
            "z_hold": float(self.z_hold),
        }


def osc_absolute_world_config(kp: float = OSC_KP) -> dict:
    """The BASIC composite config with its arm part replaced by OSC_POSITION, absolute targets in
    the world frame (setting only `type` inside BASIC fails: 6-vector limits, 3-vector action)."""
    if not (math.isfinite(kp) and kp > 0):
        raise ValueError(f"OSC kp must be a finite number > 0, got {kp}")
    cfg = load_composite_controller_config(controller="BASIC", robot="Panda")
    arm = load_part_controller_config(default_controller="OSC_POSITION")
    arm["input_type"] = "absolute"
    arm["input_ref_frame"] = "world"
    arm["kp"] = float(kp)
    arm["damping_ratio"] = 1.0
    arm["gripper"] = cfg["body_parts"]["right"].get("gripper", {"type": "GRIP"})
    cfg["body_parts"]["right"] = arm
    return cfg


class MarkedLift(Lift):
    """robosuite's Lift with visual-only boxes added to the world body (no collision:
    contype = conaffinity = 0), and its cube parked off the mapped workspace."""

    def __init__(self, markers, cube_xy, **kwargs):
        self._markers = list(markers)
        self._cube_xy = cube_xy
        # End-effector positions (world) at every physics sub-step of the last env.step,
        # recorded when `substeps` is a list (PandaTable.step_to sets it).
        self.substeps = None
        super().__init__(**kwargs)

    def _pre_action(self, action, policy_step=False):
        # Called once per physics sub-step, right after the forward kinematics of the current
        # state (sim.forward / step1): the end effector where it really is at that instant,
        # t_k + i * model_timestep for i = 0 .. n - 1 (docs/ROBOSUITE.md, "The loop").
        if self.substeps is not None:
            site = self.robots[0].eef_site_id["right"]
            self.substeps.append(np.array(self.sim.data.site_xpos[site], dtype=float))
        super()._pre_action(action, policy_step)

    def _load_model(self):
        super()._load_model()
        from robosuite.utils.mjcf_utils import new_body, new_geom

        for m in self._markers:
            body = new_body(name=m["name"], pos=m["pos"])
            body.append(
                new_geom(
                    name=m["name"] + "_g",
                    type=m.get("type", "box"),
                    size=m["size"],
                    rgba=m["rgba"],
                    contype=0,
                    conaffinity=0,
                    group=1,
                )
            )
            self.model.worldbody.append(body)


def region_markers(regions, tmap: TableMap) -> list[dict]:
    """One visual slab per compiled region, in world coordinates on the table top."""
    out = []
    for i, r in enumerate(regions):
        x0, x1, y0, y1 = r["box"]
        # Unbounded sides (a half-plane of a keep-in, say) are clipped to 2 m: drawn, not solved.
        x0, x1 = max(x0, -2.0), min(x1, 2.0)
        y0, y1 = max(y0, -2.0), min(y1, 2.0)
        s = tmap.scale
        cx, cy = tmap.offset[0] + s * (x0 + x1) / 2, tmap.offset[1] + s * (y0 + y1) / 2
        # Stack kinds at slightly different heights so overlapping slabs stay visible.
        lift = {"keep-in": 0.0, "keep-out": 0.001, "goal": 0.002}[r["kind"]]
        out.append(
            {
                "name": f"hclbf_region{i}",
                "kind": r["kind"],
                "interval": tuple(r["interval"]),
                "pos": (cx, cy, TABLE_TOP_Z + REGION_HEIGHT / 2 + lift),
                "size": (s * (x1 - x0) / 2, s * (y1 - y0) / 2, REGION_HEIGHT / 2),
                "rgba": RGBA[r["kind"]],
            }
        )
    return out


class PandaTable:
    """A built environment: reset, move to absolute targets, show regions by time."""

    def __init__(self, tmap: TableMap, regions=(), cube_xy=(0.3, -0.35), extra_markers=(), kp: float = OSC_KP):
        self.tmap = tmap
        self.kp = float(kp)
        # Regions first (shown by their intervals), then any extra visual markers (trails).
        self.markers = (region_markers(regions, tmap) if regions else []) + list(extra_markers)
        t0 = time.perf_counter()
        # The cube of Lift sits on the table; it is parked (fixed sampler range) where the
        # mapped workspace does not reach, so the end effector never meets it.
        sampler = UniformRandomSampler(
            name="ObjectSampler",
            x_range=[cube_xy[0], cube_xy[0]],
            y_range=[cube_xy[1], cube_xy[1]],
            rotation=0.0,
            ensure_object_boundary_in_range=False,
            ensure_valid_placement=False,
            reference_pos=np.array((0, 0, TABLE_TOP_Z)),
            z_offset=0.01,
        )
        kwargs = dict(
            robots="Panda",
            controller_configs=osc_absolute_world_config(kp),
            control_freq=CONTROL_FREQ,
            has_renderer=False,
            has_offscreen_renderer=False,  # pictures: render.py uses mujoco.Renderer directly
            use_camera_obs=False,
            use_object_obs=False,
            horizon=10**7,
            ignore_done=True,
            hard_reset=False,
            initialization_noise=None,  # the same home pose in every episode
            placement_initializer=sampler,
        )
        self.env = MarkedLift(self.markers, cube_xy, **kwargs)
        self.build_seconds = time.perf_counter() - t0
        self._geom_ids = {}
        self.obs = None

    # --- episode --------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        self.obs = self.env.reset()
        arm = self.env.robots[0].part_controllers["right"]
        # Orientation held fixed: "desired" updates the goal orientation from the previous goal
        # (the pose at reset), not from the achieved one, so it does not drift with the arm.
        arm.set_goal_update_mode("desired")
        self.home_quat = np.array(self.obs["robot0_eef_quat"])
        m = self.env.sim.model
        self._geom_ids = {mk["name"]: m.geom_name2id(mk["name"] + "_g") for mk in self.markers}
        self.show_regions(0.0)
        return self.eef()

    def eef(self) -> np.ndarray:
        return np.array(self.obs["robot0_eef_pos"], dtype=float)

    def orientation_error(self) -> float:
        """Angle (rad) between the current end-effector orientation and the one at reset."""
        q0, q1 = self.home_quat, np.array(self.obs["robot0_eef_quat"])
        d = abs(float(np.dot(q0, q1))) / (np.linalg.norm(q0) * np.linalg.norm(q1))
        return 2.0 * math.acos(min(1.0, d))

    def step_to(self, target_world) -> np.ndarray:
        """One control step toward the absolute world target (x, y, z); gripper at its default
        (0: the GRIP controller's neutral command). Returns the measured end effector."""
        action = np.array([target_world[0], target_world[1], target_world[2], 0.0])
        self.obs, _, _, _ = self.env.step(action)
        return self.eef()

    def step_tracked(self, target_world):
        """`step_to`, also returning the end effector (world) at the start of every physics
        sub-step of the control period (25 at 500 Hz physics and 20 Hz control): what the arm
        did between two samples, momentum overshoot included."""
        self.env.substeps = []
        try:
            w = self.step_to(target_world)
            subs = self.env.substeps
        finally:
            self.env.substeps = None
        return w, subs

    @property
    def physics_dt(self) -> float:
        return float(self.env.model_timestep)

    def show_regions(self, t: float) -> None:
        """Time-varying regions: a region is drawn while t lies in its interval, hidden
        (alpha 0) otherwise."""
        m = self.env.sim.model
        for mk in self.markers:
            if "interval" not in mk:
                continue
            a, b = mk["interval"]
            rgba = list(mk["rgba"])
            if not (a <= t <= b):
                rgba[3] = 0.0
            m.geom_rgba[self._geom_ids[mk["name"]]] = rgba

    def move_home_to(self, p_world, speed=0.1, settle_steps=40, tol=0.002, max_settle=200):
        """Bring the end effector from wherever it is to `p_world` along a straight line at
        `speed` (m/s), then hold the target until it is within `tol` (or `max_settle` steps).
        Returns the residual error (m)."""
        start = self.eef()
        goal = np.array(p_world, dtype=float)
        dist = float(np.linalg.norm(goal - start))
        n = max(1, int(math.ceil(dist / (speed / CONTROL_FREQ))))
        for k in range(1, n + 1):
            self.step_to(start + (goal - start) * (k / n))
        for k in range(max_settle):
            self.step_to(goal)
            if k + 1 >= settle_steps and np.linalg.norm(self.eef() - goal) <= tol:
                break
        return float(np.linalg.norm(self.eef() - goal))


def make_env(**kwargs) -> PandaTable:
    return PandaTable(**kwargs)


_ = suite  # robosuite is imported for its registration side effects
