"""``repatt-replay render``: the run frame by frame, as the paper's snapshots draw it.

:func:`frames` rebuilds the run at evenly spaced log times from the recorded topics
(robots from ``odom``, their colours from ``state``, delivered from ``/world/delivered``,
ground targets, arena and nest from ``/world/markers``: :mod:`repatt_ros.ros.markers`
reads them back); :func:`render` draws them (:func:`sim_world.snapshots.draw_arena`, its
colours) into PNGs, a GIF or an MP4.  Positions in m in odom (the world frame), times in s.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Iterator

import numpy as np

from repatt_ros.core.params import load_params
from repatt_ros.ros.markers import apply_markers, arena_half_sizes, ground_targets, nest_disc, obstacle_rows
from repatt_ros.ros.wire import protocol, topics
from repatt_ros.tools.mcap.reading import damage_warnings
from repatt_ros.tools.replay.log import (channels, open_log, open_reader, ReplayError, robots_in,
                                         run_metadata, time_range)
from sim_world.snapshots import draw_arena


@dataclass
class Frame:
    """The run at one frame time: what the log says had happened up to ``time_s``."""

    time_s: float
    robots: list = field(default_factory=list)      # (x, y, state) per robot seen so far
    targets: np.ndarray | None = None               # N x 2 ground targets (markers), or None
    delivered: int | None = None
    total: int | None = None


def _robot_radius() -> float:
    return load_params().robot.radius


@dataclass
class Geometry:
    """What is drawn besides the robots.

    Arena half sizes, nest radius and centre, robot radius (m; default config/params.yaml's
    robot.radius), the number of targets and the obstacles (rows float [o, 6] of the
    "obstacles" markers, :func:`repatt_ros.ros.markers.obstacle_rows`; None: none).
    """

    half_x: float
    half_y: float
    nest_radius: float = 0.0
    nest: tuple = (0.0, 0.0)
    radius: float = field(default_factory=_robot_radius)
    total: int | None = None
    obstacles: object = None


def geometry(path, meta: dict | None = None) -> Geometry:
    """Return the arena, nest and robot size from the run metadata.

    world_size, world.nest_radius, robot.radius, targets, falling back to defaults of
    config/params.yaml; a ``/world/markers`` arena / nest marker, when present, is preferred
    by :func:`frames`.
    """
    meta = run_metadata(path) if meta is None else meta
    p = load_params()
    size = p.world.size
    nest_r, radius = p.world.nest_radius, p.robot.radius
    nest, total = (0.0, 0.0), None
    if meta:
        world = meta.get("world") or {}
        size = float(world.get("world_size", size))
        if world.get("targets") is not None:
            total = int(world["targets"])
        ctrl = meta.get("controllers") or []
        if ctrl and isinstance(ctrl[0], dict):
            cp = ctrl[0].get("params") or {}
            nest_r = float(cp.get("world.nest_radius", nest_r))
            radius = float(cp.get("robot.radius", radius))
            nest = (float(ctrl[0].get("nest_x", 0.0)), float(ctrl[0].get("nest_y", 0.0)))
    return Geometry(size / 2.0, size / 2.0, nest_r, nest, radius, total)


def frame_times(path, every: float) -> list[int]:
    """Frame times (ns): the first message's log time, then every ``every`` s up to the last."""
    if not every > 0 or math.isinf(every):
        raise ReplayError(f"--every: {every!r} is not allowed; expected seconds > 0")
    span = time_range(path)
    if span is None:
        return []
    t0, t1 = span
    step = every * 1e9
    n = int(math.floor((t1 - t0) / step + 1e-9)) + 1
    return [t0 + int(round(k * step)) for k in range(n)]


def frames(path, every: float = 1.0, geo: Geometry | None = None, verify: bool = False) -> Iterator[Frame]:
    """Yield the run at each of :func:`frame_times`.

    Robots from ``odom``, colours from ``state``,
    delivered from ``/world/delivered``, ground targets from the latest ``/world/markers``
    "targets" marker (none drawn when the log has no markers); ``geo`` (a
    :class:`Geometry`, default :func:`geometry` of the log) is updated from the "arena" /
    "nest" markers when present.  The log is read up to the last frame's time (the damage
    met named: :func:`repatt_ros.tools.mcap.reading.damage_warnings`; ``verify``: every chunk
    checked whole).
    """
    path = open_log(path)
    times = frame_times(path, every)
    geo = geometry(path) if geo is None else geo
    info = channels(path)
    robots = robots_in(info)
    wanted = [topics.robot_topic(i, t) for i in robots for t in (topics.ODOM, topics.STATE)]
    wanted += [t for t in (topics.DELIVERED_TOPIC, topics.MARKERS_TOPIC) if t in info]
    pose: dict[int, tuple[float, float]] = {}
    state: dict[int, str] = {}
    delivered = None
    markers: dict = {}

    def snapshot(t_ns):
        _geometry_from_markers(geo, markers)
        return Frame(t_ns * 1e-9, [(pose[i][0], pose[i][1], state.get(i, ""))
                                   for i in sorted(pose)], ground_targets(markers), delivered,
                     geo.total)

    k = 0
    if not times:
        return
    with open_reader(path) as log:
        log.whole_reads = verify
        for topic, t, msg in (log.messages(wanted, decode=True) if wanted else ()):   # []: none, not all
            while k < len(times) and times[k] < t:
                yield snapshot(times[k])
                k += 1
            if k == len(times):
                break                          # past the last frame: nothing after it is drawn
            if topic == topics.DELIVERED_TOPIC:
                delivered = protocol.decode_delivered(msg)
            else:
                _take(topic, msg, pose, state, markers)
        damage_warnings(log, stacklevel=2, verify=verify)
    while k < len(times):
        yield snapshot(times[k])
        k += 1


def _take(topic: str, msg, pose: dict, state: dict, markers: dict) -> None:
    """Apply one message to the frame being built: a marker array, a robot's pose or state."""
    if topic == topics.MARKERS_TOPIC:
        apply_markers(markers, msg)
        return
    i, rel = topics.split_robot_topic(topic)
    if rel == topics.ODOM:
        pose[i] = protocol.decode_pose(msg)[:2]
    else:
        state[i] = protocol.decode_state_name(msg)


def _geometry_from_markers(geo: Geometry, markers: dict) -> None:
    """Arena and nest of ``geo`` from the latest "arena" / "nest" markers, when present."""
    half = arena_half_sizes(markers)
    if half is not None:
        geo.half_x, geo.half_y = half
    nest = nest_disc(markers)
    if nest is not None:
        geo.nest_radius, geo.nest = nest
    if any(ns == "obstacles" for ns, _ in markers):
        geo.obstacles = obstacle_rows(markers)


def output_kind(out) -> str:
    """``mp4``, ``gif`` or ``dir`` (PNG per frame) from the --out name."""
    suffix = Path(out).suffix.lower()
    if suffix in (".mp4", ".gif"):
        return suffix[1:]
    if suffix and not Path(out).is_dir():
        raise ReplayError(f"--out {out}: expected NAME.mp4, NAME.gif or a folder (PNG per frame)")
    return "dir"


def render(path, out, fps: float = 10.0, every: float = 1.0, dpi: int = 110,
           progress: bool = True, verify: bool = False) -> dict:
    """Draw the run frame by frame into ``out`` (a .mp4, a .gif or a folder of PNGs).

    ``verify``: every chunk of the log checked whole too (:func:`frames`).

    Returns ``{"out", "kind", "frames", "files"}`` (files: every file written, the PNGs of a
    folder or the video; none when no frame was drawn).
    """
    import matplotlib  # lazy: start-up, matplotlib only for the render verb (0.25 s)
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: start-up, matplotlib and tqdm only for the render verb
    from tqdm import tqdm

    path = open_log(path)
    if not fps > 0 or math.isinf(fps):
        raise ReplayError(f"--fps: {fps!r} is not allowed; expected frames per second > 0")
    kind = output_kind(out)
    out = Path(out)
    times = frame_times(path, every)
    geo = geometry(path)
    fig, ax = plt.subplots(figsize=(6, 6), dpi=dpi)
    files, images, writer, size = [], [], None, None
    if kind == "dir":
        out.mkdir(parents=True, exist_ok=True)
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
    digits = max(4, len(str(len(times))))
    bar = tqdm(total=len(times), desc="render", unit="frame", disable=not progress)
    n = 0
    try:
        for frame in frames(path, every, geo, verify=verify):
            ax.clear()
            total = f"/{frame.total}" if frame.total is not None else ""
            done = f", delivered {frame.delivered}{total}" if frame.delivered is not None else ""
            draw_arena(ax, geo.half_x, geo.half_y, geo.nest_radius, geo.nest, frame.targets,
                       frame.robots, geo.radius, title=f"t = {frame.time_s:.1f} s{done}",
                       obstacles=geo.obstacles)
            if n == 0:
                fig.tight_layout()
            if kind == "dir":
                name = out / f"frame_{n:0{digits}d}.png"
                fig.savefig(name)
                files.append(str(name))
            else:
                fig.canvas.draw()
                rgb = np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
                h, w = rgb.shape[:2]
                rgb = rgb[: h - h % 2, : w - w % 2]          # yuv420p wants even sizes
                if kind == "gif":
                    from PIL import Image  # lazy: optional dependency (pillow)
                    images.append(Image.fromarray(rgb))
                else:
                    if writer is None:
                        import imageio_ffmpeg  # lazy: optional dependency (imageio-ffmpeg)
                        size = (rgb.shape[1], rgb.shape[0])
                        writer = imageio_ffmpeg.write_frames(str(out), size, fps=fps,
                                                             macro_block_size=1,
                                                             ffmpeg_log_level="error")
                        writer.send(None)
                    writer.send(rgb.tobytes())
            n += 1
            bar.update(1)
    finally:
        bar.close()
        plt.close(fig)
        if writer is not None:
            writer.close()
    if kind == "gif" and images:
        images[0].save(out, save_all=True, append_images=images[1:],
                       duration=max(1, int(round(1000.0 / fps))), loop=0)
    if kind != "dir" and n:
        files = [str(out)]
    return {"out": str(out), "kind": kind, "frames": n, "files": files}
