"""`wallbot render`: an exported folder climbing, rendered offscreen with `mujoco.Renderer`.

The climb is the replay's (MuJoCo C, scene.xml + gait.csv). `.gif` (Pillow), `.mp4`
(ffmpeg on PATH) or `.png` (one frame, at --time). Without a display, MuJoCo needs an
offscreen GL chosen before it is imported: run with MUJOCO_GL=egl (or osmesa).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Iterator

import mujoco
import numpy as np

from wallbot_mjx import model, replay

FORMATS = (".gif", ".mp4", ".png")


def camera(m: mujoco.MjModel, d: mujoco.MjData) -> mujoco.MjvCamera:
    """A fixed camera out from the wall and down-slope of the robot, looking up-slope at its start."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = d.xpos[model.index(m).torso_body] + [0.0, 0.03, 0.0]
    cam.distance, cam.azimuth, cam.elevation = 0.8, 110.0, -55.0
    return cam


def frames(run: replay.Export, times_s, width: int, height: int,
           inclination_deg: float | None = None) -> Iterator[np.ndarray]:
    """RGB frames (height, width, 3) of the replayed climb at the given times (s, ascending)."""
    m = run.model
    angle = replay.inclination_of(m) if inclination_deg is None else inclination_deg
    d = replay.start(m)
    cam = camera(m, d)
    wanted = np.round(np.asarray(times_s) / model.TIMESTEP_S).astype(int)
    if wanted.size and not 0 <= wanted.min() <= wanted.max() <= len(run.ctrl):
        raise ValueError(f"time: the gait lasts {len(run.ctrl) * model.TIMESTEP_S:g} s")
    with mujoco.Renderer(m, height, width) as renderer:
        def shot():
            renderer.update_scene(d, cam)
            return renderer.render()

        pending = list(wanted)
        while pending and pending[0] == 0:
            pending.pop(0)
            yield shot()
        for i in replay.steps(m, d, run.ctrl, run.gravity_scale, model.gravity(angle)):
            while pending and pending[0] == i + 1:
                pending.pop(0)
                yield shot()
            if not pending:
                return


def save(images, out: Path, fps: float) -> None:
    if out.suffix == ".png":
        from PIL import Image

        Image.fromarray(next(iter(images))).save(out)
    elif out.suffix == ".gif":
        from PIL import Image

        first, *rest = [Image.fromarray(image) for image in images]
        first.save(out, save_all=True, append_images=rest, duration=round(1000 / fps), loop=0)
    else:
        ffmpeg = shutil.which("ffmpeg")
        if ffmpeg is None:
            raise ValueError("an .mp4 needs ffmpeg on PATH; write a .gif instead")
        images = iter(images)
        first = next(images)
        height, width = first.shape[:2]
        command = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
                   "-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-", "-pix_fmt", "yuv420p", str(out)]
        with subprocess.Popen(command, stdin=subprocess.PIPE) as proc:
            for image in (first, *images):
                proc.stdin.write(image.tobytes())
            proc.stdin.close()
        if proc.returncode:
            raise ValueError(f"ffmpeg failed writing {out}")


def check_gl() -> None:
    if not os.environ.get("MUJOCO_GL") and not os.environ.get("DISPLAY") and os.name == "posix":
        raise ValueError("no display: set MUJOCO_GL=egl (or osmesa) to render offscreen")


def add_arguments(parser) -> None:
    parser.add_argument("folder", help="an export folder (models/<name>/)")
    parser.add_argument("--out", required=True, help="climb.gif, climb.mp4 or frame.png")
    parser.add_argument("--inclination", type=float, help="climb angle, deg (default: the scene's gravity)")
    parser.add_argument("--fps", type=float, default=15.0, help="frames per second of the video")
    parser.add_argument("--speed", type=float, default=2.0, help="simulated seconds per video second")
    parser.add_argument("--time", type=float, help="simulated time of a .png frame, s (default: the end)")
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=360)


def main(args) -> int:
    out = Path(args.out)
    if out.suffix not in FORMATS:
        raise ValueError(f"--out: give a {', '.join(FORMATS)} file, got {out.name}")
    if args.fps <= 0 or args.speed <= 0:
        raise ValueError("--fps and --speed: must be > 0")
    check_gl()
    run = replay.load(args.folder)
    duration = len(run.ctrl) * model.TIMESTEP_S
    if out.suffix == ".png":
        times = [duration if args.time is None else args.time]
    else:
        times = np.arange(0.0, duration + 1e-9, args.speed / args.fps)
    save(frames(run, times, args.width, args.height, args.inclination), out, args.fps)
    print(f"wrote {out}")
    return 0
