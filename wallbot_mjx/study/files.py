"""Writing a results folder's files so that a killed run never leaves a partial one."""

from __future__ import annotations

import os
import socket
from pathlib import Path


def write_atomic(path: Path, content: str | bytes) -> None:
    """Writes via a temporary file and a rename: the file is whole or absent, never partial.

    The temporary name is the writer's own, so hosts sharing the folder never collide.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{socket.gethostname()}.{os.getpid()}.tmp")
    tmp.write_bytes(content.encode() if isinstance(content, str) else content)
    os.replace(tmp, path)
