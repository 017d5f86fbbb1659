"""A ROS message class by its type name, imported on demand (no rclpy import here)."""
from __future__ import annotations

import importlib


def message_class(datatype: str):
    """Return the message class of ``pkg/msg/Name`` (or ``pkg/Name``).

    ValueError for a name of another shape; ImportError / AttributeError when the package or
    the message is not installed.
    """
    parts = datatype.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        pkg, name = parts[0], parts[2]
    elif len(parts) == 2:
        pkg, name = parts
    else:
        raise ValueError(f"message type {datatype!r}: expected pkg/msg/Name")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)
