"""Write docs/data.md from wallbot_mjx/data/components.toml: every number from the world, its source,
and which are estimates (the data file is the one source; this page is its index).

    python scripts/data_doc.py            # rewrites docs/data.md
    python scripts/data_doc.py --check    # exit 1 if docs/data.md is not what the data file gives
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "wallbot_mjx" / "data" / "components.toml"
PAGE = ROOT / "docs" / "data.md"
HEADER = """# The data file: every number from the world, and its source

Generated from `wallbot_mjx/data/components.toml` by `python scripts/data_doc.py` (a test checks that
it is up to date). Values are SI unless the key names a unit. **Estimate** marks a number no datasheet
gives; its comment says how it was reasoned. What the main estimates move is measured in
[model.md](model.md) ("How far the front rests on estimates"); a builder replaces them with
measurements through `wallbot calibrate` ([calibration.md](calibration.md)).
"""


def key_comments(text: str) -> dict[tuple[str, str], str]:
    """(section, key) -> the comment after the key's value on its line."""
    out, section = {}, None
    for line in text.splitlines():
        if header := re.match(r"^\[(.+)\]\s*$", line):
            section = header.group(1)
        elif (entry := re.match(r"^(\w+)\s*=\s*[^#]+#\s*(.*)$", line)) and section:
            out[(section, entry.group(1))] = entry.group(2).strip()
    return out


def cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def page() -> str:
    text = DATA.read_text()
    data, comments = tomllib.loads(text), key_comments(text)
    lines = [HEADER]
    estimates = sum("estimate" in c.lower() for c in comments.values())
    lines.append(f"{estimates} of the file's values are marked as estimates.\n")
    for group, entries in data.items():
        lines.append(f"## {group}\n")
        sections = entries.items() if all(isinstance(v, dict) for v in entries.values()) else [(None, entries)]
        for name, fields in sections:
            section = group if name is None else f"{group}.{name}"
            if name is not None:
                lines.append(f"### {name}\n")
            rows = [(k, v) for k, v in fields.items() if k != "source" and not isinstance(v, dict)]
            if rows:
                lines.append("| key | value | note |\n| --- | --- | --- |")
                for key, value in rows:
                    note = comments.get((section, key), "")
                    flag = "**estimate**: " if "estimate" in note.lower() else ""
                    lines.append(f"| `{key}` | {cell(value)} | {flag}{cell(note.replace('estimate: ', '', 1))} |")
                lines.append("")
            if "source" in fields:
                lines.append(f"Source: {fields['source']}\n")
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str]) -> int:
    text = page()
    if "--check" in argv:
        if PAGE.read_text() != text:
            print("docs/data.md is out of date: run python scripts/data_doc.py", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
