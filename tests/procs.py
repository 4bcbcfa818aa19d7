"""Process helpers shared by the tests that kill or interrupt worker processes."""

from __future__ import annotations

import os


def alive(pid: int) -> bool:
    """True while a process with this pid exists (a zombie counts until it is reaped)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True
