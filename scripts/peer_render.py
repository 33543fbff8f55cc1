#!/usr/bin/env python3
"""The peer for the wrist-render benchmark: MuJoCo's own Python renderer on the same scene and view
(arm at its home posture, 64x64 wrist camera) as `cargo run --release --example render_loop`.
Needs `pip install mujoco==3.17.0`; run with LP_NUM_THREADS=0 MUJOCO_GL=egl."""
import os, sys, time
import mujoco
path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "scenes", "arm.xml")
secs = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
m = mujoco.MjModel.from_xml_path(path)
d = mujoco.MjData(m)
d.qpos[:7] = [0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 0.17453]
d.qpos[7:9] = 0.045
mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, 64, 64)
opt = mujoco.MjvOption()
opt.sitegroup[:] = 0
for _ in range(50):
    r.update_scene(d, camera="wrist", scene_option=opt); r.render()
t = time.time(); n = 0
while time.time() - t < secs:
    r.update_scene(d, camera="wrist", scene_option=opt); r.render(); n += 1
print(f"python mujoco.Renderer: {n / (time.time() - t):.0f} fps")
os._exit(0)
