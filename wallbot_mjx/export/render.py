"""An exported folder climbing, rendered offscreen with `mujoco.Renderer`.

The climb is the replay's (MuJoCo C, scene.xml + gait.csv). The wall is shown as a wall: the
camera looks at it from outside, a little down-slope and to the side, with the up-slope direction
up in the picture (on a vertical wall, up is up), framed on the robot and the path the gait plans
for it so that no leg leaves the first frame; an arrow beside the robot shows gravity, and each
frame carries its time and the climb angle. `.gif` (Pillow), `.mp4` (ffmpeg on PATH) or `.png`
(one frame, at --time). Without a display, MuJoCo needs an offscreen GL chosen before it is
imported: run with MUJOCO_GL=egl (or osmesa).
"""

from __future__ import annotations

import ctypes.util
import math
import os
import shutil
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Iterator, NamedTuple

import mujoco
import numpy as np

from wallbot_mjx.engines import mujoco_c
from wallbot_mjx.robot import gait, spec
from wallbot_mjx.robot.design import Params

if TYPE_CHECKING:
    from wallbot_mjx.export.replay import Export

FORMATS = (".gif", ".png", ".mp4")
VIEW = np.array([0.3, -0.3, 0.9])  # from the robot to the camera: out from the wall, down-slope, to the right
FRAME_MARGIN = 1.1  # the framed radius over the robot's own
GRAVITY_ARROW_M = 0.15


class View(NamedTuple):
    """Where the camera is and how it is turned, in the wall frame (x right, y up-slope, z out of the wall)."""

    pos: np.ndarray  # (3,)
    forward: np.ndarray  # (3,) unit
    up: np.ndarray  # (3,) unit: the picture's up, the up-slope direction seen from pos


def view(m: mujoco.MjModel, d: mujoco.MjData, run: Export) -> View:
    """Returns the camera for the whole climb.

    It is aimed at the middle of the path the gait plans (its heading at stride / cycle over the
    gait's length), far enough to hold the robot's reach and that path.
    """
    idx = spec.index(m)
    torso = d.xpos[idx.torso_body]
    robot = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]  # every geom but the world's (wall, obstacle)
    radius = max(np.linalg.norm(d.geom_xpos[g] - torso) + m.geom_rbound[g] for g in robot)
    p = Params.from_designs(run.design)
    travel = float(p.stride_m) / float(gait.timing(p).cycle) * len(run.ctrl) * spec.TIMESTEP_S
    heading = math.radians(run.design.heading_deg)
    target = torso + 0.5 * travel * np.array([math.sin(heading), math.cos(heading), 0.0])
    half_fov = math.radians(m.vis.global_.fovy) / 2
    distance = FRAME_MARGIN * (radius + 0.5 * travel) / math.sin(half_fov)
    offset = VIEW / np.linalg.norm(VIEW)
    forward = -offset
    up = np.array([0.0, 1.0, 0.0]) - forward[1] * forward  # up-slope, square to the line of sight
    return View(target + distance * offset, forward, up / np.linalg.norm(up))


def _aim(scene: mujoco.MjvScene, at: View) -> None:
    """Points the scene's (stereo pair of) GL cameras as `at` says; the frustum stays MuJoCo's."""
    for camera in scene.camera:
        camera.pos[:], camera.forward[:], camera.up[:] = at.pos, at.forward, at.up


def _gravity_arrow(scene: mujoco.MjvScene, start: np.ndarray, gravity: np.ndarray) -> None:
    """Adds an arrow GRAVITY_ARROW_M long from `start` along gravity to the scene."""
    if scene.ngeom >= scene.maxgeom or not np.linalg.norm(gravity) > 0:
        return
    direction = gravity / np.linalg.norm(gravity)
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_ARROW,
        np.zeros(3),
        np.zeros(3),
        np.zeros(9),
        np.array([0.9, 0.2, 0.1, 1.0], np.float32),
    )
    mujoco.mjv_connector(
        scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_ARROW, 0.008, start, start + GRAVITY_ARROW_M * direction
    )
    scene.ngeom += 1


def _caption(image: np.ndarray, text: str) -> np.ndarray:
    """The frame with `text` in its top-left corner."""
    from PIL import Image, ImageDraw, ImageFont

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    font = ImageFont.load_default(size=max(10, image.shape[0] // 28))
    box = draw.textbbox((6, 4), text, font=font)
    draw.rectangle((box[0] - 3, box[1] - 2, box[2] + 3, box[3] + 2), fill=(255, 255, 255))
    draw.text((6, 4), text, fill=(20, 20, 20), font=font)
    return np.asarray(picture)


def describe(inclination_deg: float) -> str:
    """Names the climb angle as a designer does: '90° wall' and the like."""
    kind = (
        "floor"
        if inclination_deg < 15
        else "slope"
        if inclination_deg < 75
        else "wall"
        if inclination_deg <= 105
        else "overhang"
        if inclination_deg < 165
        else "ceiling"
    )
    return f"{inclination_deg:g}° {kind}"


def frames(run: Export, times_s, width: int, height: int, inclination_deg: float | None = None) -> Iterator[np.ndarray]:
    """Renders RGB frames (height, width, 3) of the replayed climb at the given times (s, ascending).

    Args:
        run: the loaded export folder.
        times_s: simulated times of the frames, s, ascending.
        width: picture width, pixels.
        height: picture height, pixels.
        inclination_deg: the climb angle, deg (default: the scene's gravity).
    """
    m = run.model
    angle = spec.inclination_of(m) if inclination_deg is None else inclination_deg
    d = run.start()
    at = view(m, d, run)
    gravity = np.asarray(spec.gravity(angle), np.float64)
    # the arrow to the right of the robot, level with its body: it never hides a leg
    arrow = d.xpos[spec.index(m).torso_body] + np.array([0.3, 0.06, 0.03])
    wanted = np.round(np.asarray(times_s) / spec.TIMESTEP_S).astype(int)
    if wanted.size and not 0 <= wanted.min() <= wanted.max() <= len(run.ctrl):
        raise ValueError(f"time: the gait lasts {len(run.ctrl) * spec.TIMESTEP_S:g} s")
    with _renderer(m, height, width) as renderer:

        def shot(step: int):
            renderer.update_scene(d)
            _aim(renderer.scene, at)
            _gravity_arrow(renderer.scene, arrow, gravity)
            return _caption(
                renderer.render(), f"t = {step * spec.TIMESTEP_S:5.2f} s   {describe(angle)}   red arrow: gravity"
            )

        pending = list(wanted)
        while pending and pending[0] == 0:
            pending.pop(0)
            yield shot(0)
        for i in mujoco_c.play(m, d, run.ctrl, run.gravity_scale, gravity):
            while pending and pending[0] == i + 1:
                pending.pop(0)
                yield shot(i + 1)
            if not pending:
                return


def save(images, out: Path, fps: float) -> None:
    """Writes `images` to `out` as a .png (the first), a .gif or an .mp4 (through ffmpeg) at `fps`."""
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
        command = [
            ffmpeg,
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            f"{width}x{height}",
            "-r",
            f"{fps:g}",
            "-i",
            "-",
            "-pix_fmt",
            "yuv420p",
            str(out),
        ]
        with subprocess.Popen(command, stdin=subprocess.PIPE) as proc:
            for image in (first, *images):
                proc.stdin.write(image.tobytes())
            proc.stdin.close()
        if proc.returncode:
            raise ValueError(f"ffmpeg failed writing {out}")


def _renderer(m: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """mujoco.Renderer, or a one-line ValueError: a size beyond the model's framebuffer, or a
    MUJOCO_GL whose library this machine lacks."""
    try:
        return mujoco.Renderer(m, height, width)
    except ValueError as err:  # MuJoCo's advice on the framebuffer spans lines
        raise ValueError("--width, --height: " + " ".join(str(err).split())) from None
    except Exception as err:
        if not type(err).__module__.startswith("OpenGL"):
            raise
        backend = os.environ.get("MUJOCO_GL")
        raise ValueError(f"MUJOCO_GL={backend}: its OpenGL library does not start ({type(err).__name__})") from None


def check_gl() -> None:
    """Raises ValueError on POSIX where neither MUJOCO_GL nor DISPLAY is set (nothing to render
    with), or where MUJOCO_GL=osmesa and the OSMesa library is not installed."""
    backend = os.environ.get("MUJOCO_GL")
    if not backend and not os.environ.get("DISPLAY") and os.name == "posix":
        raise ValueError("no display: set MUJOCO_GL=egl (or osmesa) to render offscreen")
    if backend == "osmesa" and ctypes.util.find_library("OSMesa") is None:
        raise ValueError("MUJOCO_GL=osmesa: no OSMesa library here (Debian: libosmesa6); try MUJOCO_GL=egl")
