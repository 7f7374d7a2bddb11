"""`wallbot explore results/<name> [--serve]`: the folder's explorer, one self-contained HTML page."""

from __future__ import annotations

from wallbot_mjx.cli import out_file
from wallbot_mjx.export import explorer
from wallbot_mjx.study import search
from wallbot_mjx.study.config import of_folder

# The study's readers of a folder: its config, and a robust search's worst case over its variants.
STUDY = explorer.Study(
    config_of=of_folder,
    worst_case=lambda rows, variants, config: search.worst_case(search.variant_tables(rows, variants, config), config),
)


def add_arguments(parser) -> None:
    """Adds the explore command's arguments (folder, --out, --serve, --port) to its parser."""
    parser.add_argument("folder", help="a results folder of wallbot sweep or search (results/<name>/)")
    parser.add_argument("--out", type=out_file, help=f"HTML file (default: <folder>/{explorer.EXPLORER_HTML})")
    parser.add_argument(
        "--serve",
        action="store_true",
        help="also serve the folder on 127.0.0.1 and rewrite the page while a sweep or search "
        "writes more (the page reloads); Ctrl-C stops it",
    )
    parser.add_argument("--port", type=int, default=8765, help="port for --serve (0: any free one)")


def main(args) -> int:
    """Writes the folder's explorer page, or serves it until Ctrl-C with --serve; returns the exit status."""
    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port: must be in [0, 65535], got {args.port}")
    if args.serve:
        if args.out:
            raise ValueError("--serve writes <folder>/explorer.html: leave out --out")
        server = explorer.serve(args.folder, STUDY, args.port)
        print(f"serving {server.url} (Ctrl-C stops)")
        try:
            server.thread.join()
        except KeyboardInterrupt:
            server.stop.set()
        return 0
    print(f"wrote {explorer.write(args.folder, STUDY, args.out)}")
    return 0
