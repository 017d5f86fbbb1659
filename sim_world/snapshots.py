"""PNG snapshots of a run, drawn as the paper draws them.

Targets red, searching robots white (black edge), acquiring blue, homing green,
avoiding grey, the nest black, the arena outlined.  ``signal_map=True`` shades the
noise-free repulsion (blue) and attraction (orange) field of the robots
broadcasting at that moment, from :func:`repatt_ros.signals.sense_intensities`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from repatt_ros.policy import STATE_NAMES
from repatt_ros.signals import sense_intensities

STATE_COLOURS = {"searching": "white", "acquiring": "tab:blue", "homing": "tab:green",
                 "avoiding": "0.6"}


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


def draw_snapshot(sim, path, signal_map=False, title=None):
    """Write a PNG of the current state of a :class:`sim_world.simulation.Simulation`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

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
    ax.add_patch(Rectangle((-w.half_x, -w.half_y), 2 * w.half_x, 2 * w.half_y, fill=False,
                           lw=1.5, ec="black"))
    if w.nest_radius > 0:
        ax.add_patch(Circle((0, 0), w.nest_radius, color="black", zorder=2))
    alive = w.alive
    ax.scatter(w.tx[alive], w.ty[alive], s=4, c="red", zorder=3, label="target")
    modes = sim.state.mode
    for k, name in enumerate(STATE_NAMES):
        sel = modes == k
        if not sel.any():
            continue
        for x, y in zip(w.px[sel], w.py[sel]):
            ax.add_patch(Circle((x, y), max(r, 0.004 * 2 * w.half_x), fc=STATE_COLOURS[name],
                                ec="black", lw=0.6, zorder=4))
        ax.plot([], [], "o", mfc=STATE_COLOURS[name], mec="black", ls="", label=name)
    ax.set_xlim(-w.half_x * 1.02, w.half_x * 1.02)
    ax.set_ylim(-w.half_y * 1.02, w.half_y * 1.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"t = {sim.time:.0f} s, delivered {sim.delivered}/{sim.total}")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
