"""Render the MJCF export of a scenario in MuJoCo, offscreen, to a PNG (the picture in docs/mujoco.md).

Run: MUJOCO_GL=egl .venv/bin/python tools/render_mjcf.py [--scenario contact-push] [--out docs/images/mujoco-contact-push.png]
Needs mujoco (the test extra) and an offscreen OpenGL (EGL here: Mesa's, which Chromium's packages bring).
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="contact-push")
    parser.add_argument("--out", default="docs/images/mujoco-contact-push.png")
    parser.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    args = parser.parse_args()
    import mujoco
    from matplotlib.image import imsave

    from tiltquad.cli import main as tiltquad

    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "robot.xml"
        if tiltquad(["export-mjcf", "--scenario", args.scenario, "--out", str(xml)]) != 0:
            return 2
        model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = data.body("body").xpos - np.array([0.0, 0.0, 0.12])
    camera.distance, camera.azimuth, camera.elevation = 1.6, 120.0, -25.0
    width, height = args.size
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera)
        image = renderer.render()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    imsave(args.out, image)
    print(f"wrote {args.out} ({width}x{height}, {args.scenario} at its start, MuJoCo {mujoco.__version__})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
