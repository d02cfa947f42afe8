"""The icedock command run as a user runs it: ``python -m icedock`` in a subprocess, output
captured as text (``kw``: ``cwd``, ``timeout``, ... for subprocess.run)."""

from __future__ import annotations

import subprocess
import sys


def icedock(*args, **kw) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "icedock", *map(str, args)], capture_output=True, text=True, **kw
    )
