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
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

import hclbf  # noqa: E402
from record import reposition  # noqa: E402
from scene import RGBA, TABLE_TOP_Z, PandaTable, TableMap  # noqa: E402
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
    """The view as an RGB array, and the function that maps a world point to its pixel
    (column, row) in it: the camera MuJoCo rendered with (the mean of its two eyes, as a mono
    render uses), projected through its frustum."""
    r = mujoco.Renderer(model, h, w)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    opt = mujoco.MjvOption()
    opt.geomgroup[0] = 0  # robosuite's collision geoms (group 0, green); visuals are group 1
    r.update_scene(data, camera=cam, scene_option=opt)
    eyes = [r.scene.camera[0], r.scene.camera[1]]
    pos = np.mean([e.pos for e in eyes], axis=0)
    fwd = np.mean([e.forward for e in eyes], axis=0)
    up = np.mean([e.up for e in eyes], axis=0)
    g = eyes[0]
    near, bottom, top = g.frustum_near, g.frustum_bottom, g.frustum_top
    # A zero frustum width means: from the viewport's aspect ratio.
    half_w = g.frustum_width if g.frustum_width > 0 else (top - bottom) / 2 * w / h
    right = np.cross(fwd, up)
    img = r.render().copy()
    r.close()

    def pixel(world):
        v = np.asarray(world, dtype=float) - pos
        z = float(np.dot(v, fwd))
        x = float(np.dot(v, right)) * near / z
        y = float(np.dot(v, up)) * near / z
        xn = (x - g.frustum_center) / half_w
        yn = (y - (top + bottom) / 2) / ((top - bottom) / 2)
        return (xn + 1) / 2 * w, (1 - yn) / 2 * h

    return img, pixel


def nice_ticks(lo, hi, n=5):
    """Tick values in [lo, hi] at a 1-2-5 step giving about n ticks."""
    raw = (hi - lo) / max(n - 1, 1)
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw * 0.999)
    first = math.ceil(lo / step - 1e-9) * step
    return [round(first + k * step, 10) for k in range(int((hi - first) / step + 1e-9) + 1)]


def every_text(n):
    return "every sample" if n <= 1 else f"every { {2: 'second', 3: 'third'}.get(n, f'{n}th')} sample"


FONT = os.path.join(REPO, "assets", "fonts", "DejaVuSans.ttf")


def compose(sc, eps, tmap, oblique, top, to_pixel, t_show, every):
    """The two views side by side, with a title, a caption under each, axes in scenario metres
    on the view from above (projected through its camera, on the table's surface) and a
    legend of the trails and regions."""
    h, w = top.shape[0], top.shape[1]
    font, small = ImageFont.truetype(FONT, 14), ImageFont.truetype(FONT, 11)
    title_h, axis_w, axis_h, legend_h, pad = 30, 46, 40, 66, 8
    width = w + axis_w + w + pad
    height = title_h + h + axis_h + legend_h
    img = Image.new("RGB", (width, height), (255, 255, 255))
    img.paste(Image.fromarray(oblique), (0, title_h))
    ox = w + axis_w  # the view from above starts here
    img.paste(Image.fromarray(top), (ox, title_h))
    d = ImageDraw.Draw(img)
    d.text((pad, 6), f"{sc.name}: the Panda's measured end effector ({every_text(every)}), "
           f"regions at t = {t_show:g} s", fill=(0, 0, 0), font=font)
    black = (0, 0, 0)
    # Axes of the view from above: the workspace's bounds and 1-2-5 ticks, at the table's
    # surface (where the regions are drawn), scenario metres (world = offset + scale * p).
    (x0, x1), (y0, y1) = sc.workspace
    z = TABLE_TOP_Z

    def px(p):
        wpt = tmap.to_world(p)
        u, v = to_pixel((wpt[0], wpt[1], z))
        return ox + u, title_h + v

    base = title_h + h
    d.line([(ox, base), (ox + w, base)], fill=black)
    d.line([(ox - 1, title_h), (ox - 1, base)], fill=black)
    for x in nice_ticks(x0, x1):
        u, _ = px((x, y0))
        if ox <= u <= ox + w:
            d.line([(u, base), (u, base + 5)], fill=black)
            d.text((u, base + 7), f"{x:g}", fill=black, font=small, anchor="mt")
    for y in nice_ticks(y0, y1):
        _, v = px((x0, y))
        if title_h <= v <= base:
            d.line([(ox - 6, v), (ox - 1, v)], fill=black)
            d.text((ox - 8, v), f"{y:g}", fill=black, font=small, anchor="rm")
    d.text((ox + w / 2, base + 22), "x (m, scenario)", fill=black, font=small, anchor="mt")
    d.text((ox - axis_w + 2, title_h + 4), "y (m)", fill=black, font=small)
    d.text((w / 2, base + 8), "oblique view", fill=black, font=small, anchor="mt")
    # Legend: one swatch per trail, then the regions.
    entries = []
    for j, ep in enumerate(eps):
        rgba = TRAIL_RGBA[j % len(TRAIL_RGBA)]
        kind = ep["filter"].get("kind", "none")
        name = "unfiltered" if kind == "none" else f"{kind} filter"
        s = ep["recorder"]["start"]
        entries.append((tuple(int(255 * c) for c in rgba[:3]), f"{name}, {ep['policy']['kind']} policy, "
                        f"start ({s[0]:g}, {s[1]:g})", "dot"))
    def on_table(rgba):  # a translucent region's colour over the light table top
        return tuple(int(255 * (rgba[3] * c + (1 - rgba[3]) * 0.82)) for c in rgba[:3])

    entries += [(on_table(RGBA["keep-out"]), "keep-out region (active at that time)", "box"),
                (on_table(RGBA["goal"]), "goal region", "box"), (on_table((0.55, 0.55, 0.6, 0.5)), "workspace", "box")]
    ly = base + axis_h
    for k, (colour, label, shape) in enumerate(entries):
        col, row = divmod(k, 3)
        x, y = pad + col * (width // 2), ly + row * 20
        if shape == "dot":
            d.ellipse([x + 4, y + 3, x + 12, y + 11], fill=colour)
        else:
            d.rectangle([x, y + 2, x + 16, y + 12], fill=colour)
        d.text((x + 22, y), label, fill=black, font=small)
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
    oblique, _ = render_view(model, data, (cx - 0.1, cy, TABLE_TOP_Z + 0.1), 1.9, 215.0, -35.0, w, h)
    # From above, x to the right and y up (as hclbf's own pictures), the arm made translucent
    # so the regions and trails under it stay visible.
    fade_robot(model, 0.2)
    top, to_pixel = render_view(model, data, (cx, cy, TABLE_TOP_Z), 1.15, 90.0, -90.0, w, h)
    t_show = first["steps"][-1]["t"] if args.time is None else args.time
    img = compose(sc, eps, tmap, oblique, top, to_pixel, t_show, args.every)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    tmp = args.out + ".tmp.png"
    # A 256-colour palette keeps the PNG small (the scene has few distinct colours).
    img.quantize(colors=256, method=Image.Quantize.MAXCOVERAGE).save(tmp, format="PNG", optimize=True)
    os.replace(tmp, args.out)
    env.env.close()
    print(f"wrote {args.out} ({os.path.getsize(args.out)} bytes)")


if __name__ == "__main__":
    main()
