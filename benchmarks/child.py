"""One benchmark world in a process of its own: its work timed inside the child,
so that start-up is not counted, and stopped past a time limit."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["timed_child"]


def timed_child(code, doc, path, limit):
    """Write world ``doc`` to ``path``, run ``python -c code path`` and return the
    JSON it prints, with ``process_s``; ``{"stopped_after_s": limit}`` if it
    runs over ``limit`` seconds."""
    Path(path).write_text(json.dumps(doc))
    t0 = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                             text=True, timeout=limit, check=True)
    except subprocess.TimeoutExpired:
        return {"stopped_after_s": limit}
    res = json.loads(out.stdout)
    res["process_s"] = round(time.perf_counter() - t0, 2)
    return res
