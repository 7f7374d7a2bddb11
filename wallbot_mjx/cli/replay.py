"""`wallbot replay models/<name> [--inclination DEG]`: the export in MuJoCo C beside its prediction."""

from __future__ import annotations

import json
from pathlib import Path

from wallbot_mjx.cli import inclination, out_file


def add_arguments(parser) -> None:
    """Adds the replay command's arguments (folder, --inclination, --out) to its parser."""
    parser.add_argument("folder", help="an export folder (models/<name>/)")
    parser.add_argument("--inclination", type=inclination, help="climb angle, deg (default: the scene's gravity)")
    parser.add_argument("--out", type=out_file, help="also write the records here as JSON (metrics.json's format)")


def main(args) -> int:
    """Replays an export in MuJoCo C, printing its metrics beside metrics.json's prediction; returns the exit code."""
    from wallbot_mjx.engines.fold import METRICS
    from wallbot_mjx.export import layout
    from wallbot_mjx.export.replay import replay_folder
    from wallbot_mjx.study.tables import text_table

    (row,) = replay_folder(args.folder, args.inclination)
    if args.out:
        Path(args.out).write_text(json.dumps([row], indent=2) + "\n")
    prediction = Path(args.folder) / layout.METRICS_JSON
    predicted = json.loads(prediction.read_text()) if prediction.is_file() else []  # replay.load read it
    other = next((r for r in predicted if abs(r["inclination_deg"] - row["inclination_deg"]) < 1e-6), None)
    header = ["metric", "replay (MuJoCo C)"]
    if other:
        header.append(f"prediction ({other.get('engine', 'mjx')}, metrics.json)")
    else:
        print(f"{prediction} has no prediction at {row['inclination_deg']:g} deg: the replay alone")
    print(text_table(header, [[key, row[key]] + ([other.get(key)] if other else []) for key in METRICS]))
    return 0
