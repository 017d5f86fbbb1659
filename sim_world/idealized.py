"""Idealized Foraging, the statistical lower bound of eq 6 (SPEC section 3).

    T_min = (1/N_R) [ (1/V_R) ( (N_T/R_C) 2 D_TB + (R_C - 1) D_TN ) + N_T T_P ]     (printed)

N_R robots, V_R speed (m/s), N_T targets, R_C capacity, D_TB mean distance (m) of
the targets from the nest, D_TN mean distance (m) between a target and its nearest
R_C - 1 targets, T_P processing time (s).  As printed, the hops between targets
count for one trip only; the default ``per_trip`` form ([choice]
``run.idealized_form``) counts them on each of the N_T / R_C trips:

    T_min = (1/N_R) [ (1/V_R) (N_T/R_C) (2 D_TB + (R_C - 1) D_TN) + N_T T_P ]
"""
from __future__ import annotations

import numpy as np

from sim_world.rules import goal_count


def mean_nest_distance(targets, nest=(0.0, 0.0)):
    """D_TB: mean distance (m) of targets float [m, 2] from the nest."""
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    return float(np.mean(np.hypot(t[:, 0] - nest[0], t[:, 1] - nest[1])))


def mean_neighbour_distance(targets, k):
    """D_TN: mean over targets of the mean distance (m) to its ``k`` nearest other targets."""
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    if k < 1:
        return 0.0
    if len(t) <= k:
        raise ValueError(f"need more than {k} targets for {k} nearest neighbours, got {len(t)}")
    d = np.hypot(t[:, None, 0] - t[None, :, 0], t[:, None, 1] - t[None, :, 1])
    np.fill_diagonal(d, np.inf)
    nearest = np.sort(d, axis=1)[:, :k]
    return float(nearest.mean())


def idealized_time(n_robots, speed, n_targets, capacity, d_tb, d_tn, processing_time,
                   form="per_trip"):
    """Eq 6, in seconds; ``form`` is ``per_trip`` (default) or ``printed``."""
    trips = n_targets / capacity
    if form == "per_trip":
        travel = trips * (2.0 * d_tb + (capacity - 1) * d_tn)
    elif form == "printed":
        travel = trips * 2.0 * d_tb + (capacity - 1) * d_tn
    else:
        raise ValueError(f"unknown idealized form {form!r}; expected per_trip or printed")
    return (travel / speed + n_targets * processing_time) / n_robots


def idealized_for(params, targets, n_targets=None):
    """Eq 6 for a layout and ``params``: dict with both forms and the geometry.

    ``n_targets`` defaults to the targets a run must deliver (goal_fraction of them),
    the same count T90 measures; D_TB and D_TN come from the whole layout.
    """
    c = params.controller
    n = goal_count(len(targets), params.run.goal_fraction) if n_targets is None else n_targets
    d_tb = mean_nest_distance(targets)
    d_tn = mean_neighbour_distance(targets, c.capacity - 1)
    args = (params.world.robots, params.robot.speed, n, c.capacity, d_tb, d_tn, c.processing_time)
    return {"t_min": idealized_time(*args, form=params.run.idealized_form),
            "t_min_per_trip": idealized_time(*args, form="per_trip"),
            "t_min_printed": idealized_time(*args, form="printed"),
            "d_tb": d_tb, "d_tn": d_tn, "n_targets": n}
