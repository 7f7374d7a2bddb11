"""`wallbot render models/<name> --out climb.gif`: the exported climb, rendered offscreen."""

from __future__ import annotations

from pathlib import Path

from wallbot_mjx.cli import inclination, out_file, positive


def add_arguments(parser) -> None:
    """Adds the render command's arguments (folder, --out, angle, fps, speed, time, picture size) to its parser."""
    parser.add_argument("folder", help="an export folder (models/<name>/)")
    parser.add_argument("--out", type=out_file, required=True, help="climb.gif, climb.mp4 (ffmpeg) or frame.png")
    parser.add_argument("--inclination", type=inclination, help="climb angle, deg (default: the scene's gravity)")
    parser.add_argument("--fps", type=positive, default=15.0, help="frames per second of the video")
    parser.add_argument("--speed", type=positive, default=2.0, help="simulated seconds per video second")
    parser.add_argument("--time", type=float, help="simulated time of a .png frame, s (default: the end)")
    parser.add_argument("--width", type=int, default=480, help="picture width, pixels")
    parser.add_argument("--height", type=int, default=360, help="picture height, pixels")


def main(args) -> int:
    """Renders an export folder's climb offscreen to a GIF, MP4 or PNG frame; returns the exit status."""
    import numpy as np

    from wallbot_mjx.export import replay
    from wallbot_mjx.export.render import FORMATS, check_gl, frames, save
    from wallbot_mjx.robot import spec

    out = Path(args.out)
    if out.suffix not in FORMATS:
        raise ValueError(f"--out: give a {', '.join(FORMATS)} file, got {out.name}")
    if not (args.width > 0 and args.height > 0):
        raise ValueError("--width and --height: must be > 0")
    check_gl()
    run = replay.load(args.folder)
    duration = len(run.ctrl) * spec.TIMESTEP_S
    if out.suffix == ".png":
        times = [duration if args.time is None else args.time]
    else:
        times = np.arange(0.0, duration + 1e-9, args.speed / args.fps)
    save(frames(run, times, args.width, args.height, args.inclination), out, args.fps)
    print(f"wrote {out}")
    return 0
