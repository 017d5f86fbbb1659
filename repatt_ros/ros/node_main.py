"""The ``main()`` every node of this package shares: init, spin, one-line errors, clean exit."""
from __future__ import annotations

import sys
from typing import Callable


def print_help(name: str, args=None) -> bool:
    """Print node ``name``'s parameters; return True when ``--help`` / ``-h`` comes before ``--ros-args``.

    The text is :func:`repatt_ros.ros.node_params.help_text` of the table ``name``; no node is built.
    """
    argv = list(sys.argv[1:] if args is None else args)
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    if "--help" not in own and "-h" not in own:
        return False
    from repatt_ros.ros.node_params import help_text  # lazy: rclpy (node_params): this module loads no ROS
    print(help_text(name, f"usage: {name} [--help] [--ros-args -p NAME:=VALUE ...]"))
    return True


def run_node(name: str, make_node: Callable, args=None, errors: dict | None = None,
             spin: Callable | None = None) -> int:
    """Create the node with ``make_node()``, spin it until shutdown (Ctrl-C, SIGTERM) and clean up.

    With ``--help`` it prints the node's parameters instead (:func:`print_help`) and returns 0.

    Return the exit code.

    ``errors`` maps exception types to exit codes: such an exception (a bad parameter,
    no audio device ...) prints one line ``<name>: error: <message>``, not a traceback.
    ``spin(node)`` replaces ``rclpy.spin(node)`` (e.g. spin until a future completes).
    Any other exception raised once the context is shut down (a signal that came while a
    callback published: RCLError "publisher's context is invalid") is the shutdown: no
    traceback, exit 0.
    """
    if print_help(name, args):
        return 0
    import rclpy  # lazy: rclpy, not for --help (turtlebot2's recorder imports this module ROS-free)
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
    except Exception:
        if rclpy.ok():
            raise
        # the context was shut down (SIGINT, SIGTERM) while a callback ran: its RCLError
        # ("publisher's context is invalid", a timer's ...) is the shutdown, not an error
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
