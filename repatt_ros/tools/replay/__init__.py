"""Replay of a recorded run (an MCAP log of ``repatt-swarm --record``): the logic of ``repatt-replay``.

One module per verb, their public names re-exported here (``replay.check`` ...):

* :mod:`.log` -- reading the log: :func:`open_log`, :func:`channels`, :func:`metadata`,
  :func:`run_metadata`, :func:`messages`, :func:`robots_in`, :func:`time_range`,
  :class:`ReplayError`.
* :mod:`.summary` -- :func:`summarize`: topics, message counts, duration, delivered over time.
* :mod:`.checking` -- :func:`check`: re-executes one robot's recorded sensor streams through
  the controller core (:class:`repatt_ros.core.robot_controller.RobotController`, the code
  ``controller_node`` runs, fed through the decoders of :mod:`repatt_ros.ros.wire.protocol` the
  node uses) and compares its decisions with the recorded ``cmd_vel`` / ``speaker`` /
  ``state`` / ``requests``, message by message.
* :mod:`.rendering` -- :func:`render`: draws the run frame by frame as the paper's
  snapshots do (:func:`sim_world.snapshots.draw_arena`), into PNGs, a GIF or an MP4.
* :mod:`.playback` -- :func:`play`: republishes the log onto ROS topics (raw CDR bytes, the
  recorded types), in log-time order, paced by the log time, with ``/clock``.

A truncated log (the writer was killed) is read up to its last complete record
(:func:`repatt_ros.tools.mcap.log.read_messages`, which warns with
:class:`repatt_ros.tools.mcap.log.TruncatedLog` how much was lost); everything here works
on the recovered part.  Every chunk read is validated (CRC, decompression): a damaged one
is left out and named by its log-time range
(:class:`repatt_ros.tools.mcap.reading.DamagedLog`), never read as data; ``check`` stops at
it.  Bad input raises :class:`ReplayError` (one clear line).  Only
``play`` needs rclpy; the others decode the log without it.

The names are loaded on first use (PEP 562): ``repatt-replay summary`` imports neither the
controller core (numba) nor matplotlib.
"""
import importlib

#: public name -> the module of this package that defines it
_WHERE = {
    **dict.fromkeys(("check", "controller_for", "controllers_from_params_file", "RobotCheck"), "checking"),
    **dict.fromkeys(("ChannelInfo", "channels", "MCAP_MAGIC", "messages", "metadata", "open_log",
                     "open_reader", "ReplayError", "robots_in", "RUN_METADATA", "run_metadata",
                     "summary_section", "time_range"), "log"),
    **dict.fromkeys(("message_class", "paced", "play", "qos_profile"), "playback"),
    **dict.fromkeys(("Frame", "frame_times", "frames", "Geometry", "geometry", "output_kind", "render"),
                    "rendering"),
    "summarize": "summary",
}

__all__ = [
    "MCAP_MAGIC", "RUN_METADATA", "ChannelInfo", "ReplayError", "channels", "messages",
    "metadata", "open_log", "open_reader", "robots_in", "run_metadata", "summary_section", "time_range",
    "summarize",
    "RobotCheck", "check", "controller_for", "controllers_from_params_file",
    "Frame", "Geometry", "frame_times", "frames", "geometry", "output_kind", "render",
    "message_class", "paced", "play", "qos_profile",
]


def __getattr__(name: str):
    """Return the public ``name``, importing the module that defines it (first use only)."""
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{where}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
