#!/usr/bin/env python3
"""The robot walking, rendered by MuJoCo's offscreen renderer (EGL, Mesa's
software rasteriser: no display, no GPU needed) from a hexforce-sim run:
its model (--model-xml) and its trace (--trace-csv: the body's pose and
the 18 joints each period). A camera follows the body from the left and
behind. Writes a GIF.

  sim_render.py MODEL.xml TRACE.csv OUT.gif [--title TEXT] [--fps N]

Run with build/render-venv/bin/python (MuJoCo's Python bindings and
PyOpenGL, scripts/deps). Exit status: 0 written; 1 no OpenGL context could
be made (the reason printed; scripts/demo keeps the stick figure then);
2 usage."""
import csv
import os
import sys

if len(sys.argv) < 4:
    print(__doc__)
    sys.exit(2)
model_path, trace_path, out = sys.argv[1], sys.argv[2], sys.argv[3]
title = sys.argv[sys.argv.index("--title") + 1] if "--title" in sys.argv else "hexforce-sim"
fps = int(sys.argv[sys.argv.index("--fps") + 1]) if "--fps" in sys.argv else 10
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import mujoco  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

# the physics model, dressed for the camera (a light, a floor grid, colours):
# nothing here changes what was simulated
xml = open(model_path).read()
xml = xml.replace('<mujoco model="hexforce">', '<mujoco model="hexforce">\n'
                  '<visual><headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>'
                  '<global offwidth="640" offheight="480"/></visual>\n'
                  '<asset><texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" '
                  'rgb2="0.35 0.4 0.45" width="256" height="256"/>'
                  '<material name="grid" texture="grid" texrepeat="40 40"/></asset>', 1)
xml = xml.replace('<geom name="ground" ', '<geom name="ground" material="grid" ', 1)
xml = xml.replace('<worldbody>', '<worldbody>\n<light directional="true" pos="0 0 5" dir="0.3 0.3 -1"/>', 1)
xml = xml.replace('<geom class="limb" type="box"', '<geom class="limb" type="box" rgba="0.85 0.55 0.2 1"', 1)
model = mujoco.MjModel.from_xml_string(xml)
data = mujoco.MjData(model)
try:
    renderer = mujoco.Renderer(model, 360, 480)
except Exception as e:   # no EGL display or driver: say so, the caller falls back
    print("sim_render: no OpenGL context (%s): %s" % (os.environ["MUJOCO_GL"], e))
    sys.exit(1)

rows = list(csv.DictReader(open(trace_path)))
if not rows or "qw" not in rows[0]:
    print("sim_render: %s has no pose columns (qw.., q11..q63): a hexforce-sim --trace-csv is needed"
          % trace_path)
    sys.exit(2)
root = model.joint("root").qposadr[0]
joints = [(model.joint("q%d%d" % (leg, j)).qposadr[0], "q%d%d" % (leg, j))
          for leg in range(1, 7) for j in range(1, 4)]

camera = mujoco.MjvCamera()
camera.type = mujoco.mjtCamera.mjCAMERA_FREE
camera.distance = 1.6
camera.elevation = -22
camera.azimuth = 135

period = float(rows[1]["t"]) - float(rows[0]["t"]) if len(rows) > 1 else 0.002
step = max(1, int(round(1.0 / (fps * period))))
frames = []
for r in rows[::step]:
    data.qpos[root:root + 3] = [float(r["x"]), float(r["y"]), float(r["z"])]
    data.qpos[root + 3:root + 7] = [float(r["qw"]), float(r["qx"]), float(r["qy"]), float(r["qz"])]
    for adr, name in joints:
        data.qpos[adr] = float(r[name])
    mujoco.mj_forward(model, data)
    camera.lookat[:] = [float(r["x"]), float(r["y"]), float(r["z"]) - 0.15]
    renderer.update_scene(data, camera)
    image = Image.fromarray(renderer.render())
    stance = "".join("S" if r["mode%d" % j] != "0" else "-" for j in range(1, 7))
    ImageDraw.Draw(image).text((8, 8), "%s  t = %.2f s  legs 1-6: %s" % (title, float(r["t"]), stance),
                               fill=(255, 255, 255))
    frames.append(image)
frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
print("sim_render: %s (%d frames, MuJoCo offscreen, %s; S: a foot in stance)"
      % (out, len(frames), os.environ["MUJOCO_GL"]))
