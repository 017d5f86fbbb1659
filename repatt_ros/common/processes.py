"""Child processes that do not outlive their parent."""
from __future__ import annotations

import ctypes
import signal

try:    # loaded at import, not in a forked child: the parent may run threads (output pumps)
    _LIBC = ctypes.CDLL("libc.so.6", use_errno=True)
except OSError:
    _LIBC = None


def die_with_parent() -> None:
    """Linux: deliver SIGTERM to this process when its parent dies (no orphans).

    Call it in the child (``subprocess.Popen(preexec_fn=die_with_parent)``, or first thing in
    a child's ``main``); without ``libc.so.6`` it does nothing.
    """
    if _LIBC is not None:
        _LIBC.prctl(1, signal.SIGTERM)     # PR_SET_PDEATHSIG
