"""A picture of the scene: the Panda at the table, the scenario's regions (keep-out red, goal
green), and recorded episodes drawn as trails of small visual spheres at the measured
end-effector positions. Offscreen on the CPU (MUJOCO_GL=egl with Mesa, or osmesa).

    MUJOCO_GL=egl python render.py EPISODE.json [EPISODE.json ...] --out docs/robosuite/scene.png

The arm is shown at the final measured position of the first episode (it is driven there the
way the recorder repositions it); regions are shown as they are at --time (default: the first
episode's last time).
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

import hclbf  # noqa: E402
from record import reposition  # noqa: E402
from scene import TABLE_TOP_Z, PandaTable, TableMap  # noqa: E402
from scenes import REPO  # noqa: E402

TRAIL_RGBA = [(1.0, 0.85, 0.0, 1.0), (0.8, 0.0, 0.8, 1.0), (0.0, 0.7, 0.9, 1.0), (1.0, 0.5, 0.0, 1.0)]


def trail_markers(episodes, tmap, every):
    out = []
    for j, ep in enumerate(episodes):
        rgba = TRAIL_RGBA[j % len(TRAIL_RGBA)]
        pts = [s["p"] for s in ep["steps"]][::every] + [ep["steps"][-1]["p"]]
        for i, p in enumerate(pts):
            w = tmap.to_world(p)
            # Trails drawn just above the table slabs, so they read from above and from the side.
            out.append({"name": f"hclbf_trail{j}_{i}", "type": "sphere", "pos": (w[0], w[1], TABLE_TOP_Z + 0.012),
                        "size": (0.005,), "rgba": rgba})
    return out


def fade_robot(model, alpha):
    """Set the opacity of every geom of the arm and gripper (and of their materials)."""
    for g in range(model.ngeom):
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) or ""
        if body.startswith(("robot0_", "gripper0_")):
            model.geom_rgba[g][3] = alpha
            if model.geom_matid[g] >= 0:
                model.mat_rgba[model.geom_matid[g]][3] = alpha


def render_view(model, data, lookat, distance, azimuth, elevation, w, h):
    r = mujoco.Renderer(model, h, w)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    opt = mujoco.MjvOption()
    opt.geomgroup[0] = 0  # robosuite's collision geoms (group 0, green); visuals are group 1
    r.update_scene(data, camera=cam, scene_option=opt)
    img = r.render().copy()
    r.close()
    return img


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("episodes", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--time", type=float, default=None)
    ap.add_argument("--every", type=int, default=3, help="draw every n-th sample")
    ap.add_argument("--width", type=int, default=480)
    ap.add_argument("--height", type=int, default=360)
    args = ap.parse_args()
    eps = [json.load(open(p)) for p in args.episodes]
    first = eps[0]
    for ep in eps[1:]:
        if ep["scenario_hash"] != first["scenario_hash"] or ep["recorder"]["map"] != first["recorder"]["map"]:
            raise SystemExit(f"{args.episodes}: the episodes of one picture must share scenario and map")
    m = first["recorder"]["map"]
    tmap = TableMap(offset=tuple(m["offset"]), z_hold=m["z_hold"])
    sc = hclbf.Scenario.load(os.path.join(REPO, first["scenario_path"]))
    if sc.hash != first["scenario_hash"]:
        raise SystemExit(f"{first['scenario_path']} changed since the episode was recorded (hash differs)")
    (x0, x1), (y0, y1) = sc.workspace
    lo, hi = tmap.to_world([x0, y0]), tmap.to_world([x1, y1])
    # The workspace itself: a faint grey slab under the regions.
    ws = {"name": "hclbf_workspace", "pos": ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, TABLE_TOP_Z + 0.0005),
          "size": ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, 0.0005), "rgba": (0.55, 0.55, 0.6, 0.5)}
    env = PandaTable(tmap, regions=sc.regions(), extra_markers=[ws] + trail_markers(eps, tmap, args.every))
    env.reset()
    reposition(env, tmap.to_world(first["steps"][-1]["p"]))
    env.show_regions(first["steps"][-1]["t"] if args.time is None else args.time)
    model, data = env.env.sim.model._model, env.env.sim.data._data
    mujoco.mj_forward(model, data)
    cx, cy = tmap.offset
    w, h = args.width, args.height
    oblique = render_view(model, data, (cx - 0.1, cy, TABLE_TOP_Z + 0.1), 1.9, 215.0, -35.0, w, h)
    # From above, x to the right and y up (as hclbf's own pictures), the arm made translucent
    # so the regions and trails under it stay visible.
    fade_robot(model, 0.2)
    top = render_view(model, data, (cx, cy, TABLE_TOP_Z), 1.15, 90.0, -90.0, w, h)
    img = Image.fromarray(np.concatenate([oblique, top], axis=1))
    d = ImageDraw.Draw(img)
    d.text((8, 8), f"{sc.name}: " + ", ".join(f"{e['filter'].get('kind', 'none')} start {e['recorder']['start']}"
                                               for e in eps), fill=(255, 255, 255))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    tmp = args.out + ".tmp.png"
    # A 256-colour palette keeps the PNG small (the scene has few distinct colours).
    img.quantize(colors=256, method=Image.Quantize.MAXCOVERAGE).save(tmp, format="PNG", optimize=True)
    os.replace(tmp, args.out)
    env.env.close()
    print(f"wrote {args.out} ({os.path.getsize(args.out)} bytes)")


if __name__ == "__main__":
    main()
