"""Kaplan-Meier curves of an experiment's T90 where some of its runs are censored.

A report's bar figure shows means, and a mean of survivors hides the runs that never
reached 90 % of the targets.  :func:`survival_figure` draws, for every x group of the
report (distribution, world size where there are several, the other axes) that holds a
censored run, the Kaplan-Meier estimate S(t) = P(T90 > t) of each level: the share of
runs not yet at 90 % against simulated time t (s), the time cap dotted.  A level none
of whose runs finished stays at 1 up to the cap.

Shape: one panel per such group, at most four panels a row; one step curve per level in
the report's level order, labelled with its censored count.
"""
from __future__ import annotations

import math

from matplotlib.figure import Figure

from repatt_ros.tools.experiments.stats import survival
from repatt_ros.tools.experiments.stats.rows import truthy

#: panels per row of the figure
COLUMNS = 4
#: line styles in level order, so that equal curves (two levels never finishing) stay apart
STYLES = ("-", "--", "-.", ":")


def _world(value) -> str:
    try:
        return f"{float(value):g} m"
    except (TypeError, ValueError):
        return str(value)


def censored_groups(rows, x_keys) -> list[tuple]:
    """Return the x groups (tuples of the ``x_keys`` values, in row order) that hold a censored run."""
    found = []
    for r in rows:
        x = tuple(r.get(k) for k in x_keys)
        if truthy(r.get("censored", False)) and x not in found:
            found.append(x)
    return found


def survival_figure(rows, level_key, levels, x_keys, title):
    """Draw Kaplan-Meier curves of T90 per level in each x group with a censored run (or None).

    ``rows``: results.csv rows; ``level_key``: the column of the compared levels;
    ``levels``: their order; ``x_keys``: the columns of one x group.
    """
    groups = censored_groups(rows, x_keys)
    if not groups:
        return None
    ncols = min(COLUMNS, len(groups))
    nrows = math.ceil(len(groups) / ncols)
    fig = Figure(figsize=(max(5.5, 3.6 * ncols + 0.4), 2.7 * nrows + 0.6), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    for i, x in enumerate(groups):
        ax = axes[i // ncols][i % ncols]
        members = [r for r in rows if tuple(r.get(k) for k in x_keys) == x]
        caps = []
        for j, level in enumerate(levels):
            of_level = [r for r in members if r.get(level_key) == level]
            if not of_level:
                continue
            t, reached = survival.observations(of_level)
            xs, ys = survival.kaplan_meier(t, reached)
            n_cens = int((~reached).sum())
            ax.step([0.0, *xs], [1.0, *ys], where="post", lw=1.4, ls=STYLES[j % len(STYLES)],
                    color=f"C{j}", label=f"{level} ({n_cens}/{t.size} cens.)")
            if n_cens:
                caps.append(float(t[~reached].max()))
        for cap in sorted(set(caps)):
            ax.axvline(cap, color="0.6", ls=":", lw=0.8)
        ax.set_title(", ".join(_world(v) if k == "world_size" else f"{v}" for k, v in zip(x_keys, x)),
                     fontsize=8)
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=6, frameon=False, loc="lower left")
    for j in range(len(groups), nrows * ncols):
        axes[j // ncols][j % ncols].set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("simulated time (s); dotted: the cap")
    for row in axes:
        row[0].set_ylabel("share of runs not at 90 %")
    fig.suptitle(title, fontsize=10)
    return fig
