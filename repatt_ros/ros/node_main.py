"""The ``main()`` every node of this package shares: init, spin, one-line errors, clean exit."""
from __future__ import annotations

import sys
from typing import Callable


def run_node(name: str, make_node: Callable, args=None, errors: dict | None = None,
             spin: Callable | None = None) -> int:
    """Create the node with ``make_node()``, spin it until shutdown (Ctrl-C, SIGTERM) and clean up.

    Return the exit code.

    ``errors`` maps exception types to exit codes: such an exception (a bad parameter,
    no audio device ...) prints one line ``<name>: error: <message>``, not a traceback.
    ``spin(node)`` replaces ``rclpy.spin(node)`` (e.g. spin until a future completes).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    errors = errors or {}
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = make_node()
        (spin or rclpy.spin)(node)
    except tuple(errors) as exc:
        code = next(c for t, c in errors.items() if isinstance(exc, t))
        msg = str(exc)
        if msg:
            sys.stderr.write(f"{name}: error: {msg}\n")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
