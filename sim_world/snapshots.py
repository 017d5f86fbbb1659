"""PNG snapshots of a run, drawn as the paper draws them.

Targets red, robots coloured by state (``display`` section of ``config/params.yaml``,
by default searching white with a black edge, acquiring blue, homing green, avoiding
grey), the nest black, the obstacles (``world.obstacles`` and a static source's disc)
dark grey in their shapes, the arena outlined.  ``signal_map=True`` shades the
noise-free repulsion (blue) and attraction (orange) field of the robots
broadcasting at that moment, from :func:`repatt_ros.core.signals.sense_intensities`.
"""
from __future__ import annotations

from functools import lru_cache
import math
from pathlib import Path

import numpy as np

from repatt_ros.core.params import load_params, state_colors
from repatt_ros.core.policy import STATE_NAMES
from repatt_ros.core.shapes import SHAPE_BOX, SHAPE_DISC
from repatt_ros.core.signals import sense_intensities


@lru_cache(maxsize=1)
def _default_look():
    """(robot radius m, state -> RGBA) of the configured defaults (config/params.yaml)."""
    params = load_params()
    return params.robot.radius, state_colors(params)


def signal_field(sim, resolution=120):
    """Noise-free intensity of both signals on a grid over the arena.

    Returns ``(xs [resolution], ys [resolution], field [resolution, resolution, 2])``,
    field[iy, ix, k] the intensity of type k at (xs[ix], ys[iy]).
    """
    w = sim.world
    xs = np.linspace(-w.half_x, w.half_x, resolution)
    ys = np.linspace(-w.half_y, w.half_y, resolution)
    gx, gy = np.meshgrid(xs, ys)
    out = np.zeros((gx.size, 2))
    quiet = sim.core._replace(noisy=False)
    sense_intensities(gx.ravel().copy(), gy.ravel().copy(), w.ex.copy(), w.ey.copy(),
                      w.e_on.copy(), False, quiet, np.random.default_rng(0), out)
    return xs, ys, out.reshape(resolution, resolution, 2)


OBSTACLE_COLOR = "#555555"


def draw_obstacles(ax, rows, color=OBSTACLE_COLOR) -> None:
    """Draw obstacle rows (float [o, 6], :func:`repatt_ros.core.shapes.obstacle_rows`) on ``ax``, filled.

    A disc as a circle, a box as a rectangle, a thick segment as its rectangle with a
    disc of half its thickness at each end.
    """
    from matplotlib.patches import Circle, Rectangle  # lazy: matplotlib, only when a figure is drawn
    for code, x0, y0, x1, y1, e in np.asarray(rows, dtype=float).reshape(-1, 6):
        if int(code) == SHAPE_DISC:
            ax.add_patch(Circle((x0, y0), e, color=color, zorder=2))
        elif int(code) == SHAPE_BOX:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=color, zorder=2))
        else:
            angle = math.atan2(y1 - y0, x1 - x0)
            sx, sy = e * math.sin(angle), -e * math.cos(angle)      # to the segment's right side
            ax.add_patch(Rectangle((x0 + sx, y0 + sy), math.hypot(x1 - x0, y1 - y0), 2 * e,
                                   angle=math.degrees(angle), color=color, zorder=2))
            for cx, cy in ((x0, y0), (x1, y1)):
                ax.add_patch(Circle((cx, cy), e, color=color, zorder=2))


def draw_arena(ax, half_x: float, half_y: float, nest_radius: float = 0.0, nest=(0.0, 0.0),
               targets=None, robots=(), radius: float | None = None, title: str | None = None,
               legend: bool = True, colors=None, obstacles=None) -> None:
    """Draw one snapshot on ``ax`` as the paper does.

    The arena outlined (``[-half_x, half_x] x [-half_y, half_y]``, m), the nest black,
    ``obstacles`` (rows float [o, 6], :func:`draw_obstacles`; None: none) dark grey,
    ``targets`` (N x 2, world frame, m) red, ``robots`` an iterable of (x, y, state name)
    drawn as discs of ``radius`` m (at least 0.4 % of the arena) coloured by state:
    ``colors`` maps each state name to RGBA as :func:`repatt_ros.core.params.state_colors`
    returns it.  ``radius`` / ``colors`` None: the configured defaults (``robot.radius``,
    ``display``).
    """
    default_radius, default_colors = _default_look()
    radius = default_radius if radius is None else radius
    colors = default_colors if colors is None else colors
    from matplotlib.patches import Circle, Rectangle  # lazy: matplotlib, only when a figure is drawn (0.25 s)

    ax.add_patch(Rectangle((-half_x, -half_y), 2 * half_x, 2 * half_y, fill=False, lw=1.5,
                           ec="black"))
    if nest_radius > 0:
        ax.add_patch(Circle(tuple(nest), nest_radius, color="black", zorder=2))
    if obstacles is not None:
        draw_obstacles(ax, obstacles)
    if targets is not None and len(targets):
        t = np.asarray(targets, dtype=float).reshape(-1, 2)
        ax.scatter(t[:, 0], t[:, 1], s=4, c="red", zorder=3, label="target")
    robots = list(robots)
    size = max(radius, 0.004 * 2 * half_x)
    for name in STATE_NAMES:
        mine = [(x, y) for x, y, s in robots if s == name]
        if not mine:
            continue
        for x, y in mine:
            ax.add_patch(Circle((x, y), size, fc=colors[name], ec="black", lw=0.6,
                                zorder=4))
        ax.plot([], [], "o", mfc=colors[name], mec="black", ls="", label=name)
    other = [(x, y) for x, y, s in robots if s not in STATE_NAMES]   # no state recorded yet:
    for x, y in other:                                                 # the start state's colour
        ax.add_patch(Circle((x, y), size, fc=colors[STATE_NAMES[0]], ec="black", lw=0.6, zorder=4))
    ax.set_xlim(-half_x * 1.02, half_x * 1.02)
    ax.set_ylim(-half_y * 1.02, half_y * 1.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)
    if legend and (robots or (targets is not None and len(targets))):
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)


def save_figure(fig, path) -> Path:
    """Write ``fig`` to ``path`` (folders made) and close it."""
    import matplotlib.pyplot as plt  # lazy: matplotlib, only when a figure is drawn (0.25 s)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def snapshot_png(path, half_x, half_y, nest_radius=0.0, targets=None, robots=(), radius=None,
                 title=None, colors=None, obstacles=None) -> Path:
    """Return a PNG of one state given as plain arrays (see :func:`draw_arena` for the arguments)."""
    import matplotlib  # lazy: matplotlib, only when a figure is drawn (0.25 s)
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib, after the Agg backend is chosen
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    draw_arena(ax, half_x, half_y, nest_radius, targets=targets, robots=robots, radius=radius,
               title=title, colors=colors, obstacles=obstacles)
    fig.tight_layout()
    return save_figure(fig, path)


def draw_snapshot(sim, path, signal_map=False, title=None):
    """Write a PNG of the current state of a :class:`sim_world.engine.simulation.Simulation`."""
    import matplotlib  # lazy: matplotlib, only when a figure is drawn (0.25 s)
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib, after the Agg backend is chosen

    w, r = sim.world, sim.core.radius
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    if signal_map:
        xs, ys, field = signal_field(sim)
        extent = (xs[0], xs[-1], ys[0], ys[-1])
        for k, cmap in ((0, "Blues"), (1, "Oranges")):
            f = field[:, :, k]
            if f.max() > 0:
                ax.imshow(np.ma.masked_less_equal(f, 0), origin="lower", extent=extent,
                          cmap=cmap, alpha=0.45, vmin=0, vmax=f.max(), zorder=0)
    alive = w.alive
    robots = [(x, y, STATE_NAMES[int(m)]) for x, y, m in zip(w.px, w.py, sim.state.mode)]
    draw_arena(ax, w.half_x, w.half_y, w.nest_radius, targets=np.stack([w.tx[alive], w.ty[alive]], 1),
               robots=robots, radius=r, colors=state_colors(sim.params), obstacles=w.obstacles,
               title=title or f"t = {sim.time:.0f} s, delivered {sim.delivered}/{sim.total}")
    fig.tight_layout()
    return save_figure(fig, path)
