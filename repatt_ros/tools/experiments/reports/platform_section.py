"""The per-platform section of an experiment report whose rows ran on both platforms.

Where the rows of a ``cells`` report ran on the fast engine and on the ROS 2 stack (a
``platform`` axis), :func:`platform_section` states, for each compared pair of levels
(the definition's ``compare``) and each distribution and world, the verdict on each
platform from a two-sided Welch test at p < 0.05 (the level faster, slower, or no
significant difference), whether the two platforms give the same verdict, and per level
the Welch test of the ROS stack's T90 against the engine's (do the platforms give the
same times?).  Censored runs are counted and left out of the tests, as in the report's
other Welch tables.
"""
from __future__ import annotations

from repatt_ros.tools.experiments.stats.summary import compare, ordered_levels


UNTESTED = "not tested (too few runs reached the goal on a side)"


def _verdict(c, a, b) -> str:
    if c["p"] is None:
        return UNTESTED
    if not c["significant"]:
        return "no significant difference"
    return f"{a} faster" if c["mean_a"] < c["mean_b"] else f"{a} slower"


def _f(x, digits=1):
    return "n/a" if x is None else f"{x:.{digits}f}"


def _p(x):
    return "n/a" if x is None else f"{x:.3g}"


def _agreement(verdicts: dict, ratios: dict, platforms: list) -> str:
    """Say whether the platforms' verdicts agree; not compared where one is missing or untested.

    Where the verdicts differ but the mean ratio A / B lies on the same side of 1 on every
    platform, the sentence says so: the platforms then differ in significance, not in direction.
    """
    each = "; ".join(f"{p}: {verdicts.get(p, 'no runs')}" for p in platforms)
    if len(verdicts) < len(platforms) or UNTESTED in verdicts.values():
        return f"not compared ({each})."
    if len(set(verdicts.values())) == 1:
        return f"the platforms agree ({next(iter(verdicts.values()))})."
    sides = {(r > 1.0) - (r < 1.0) for r in ratios.values() if r is not None}
    if len(sides) == 1 and 0 not in sides:
        side = "> 1" if sides == {1} else "< 1"
        shown = ", ".join(f"{p} {ratios[p]:.3f}" for p in platforms)
        return (f"the platforms differ in significance, not in direction ({each}; A / B {side} on "
                f"both: {shown}).")
    return f"the platforms differ: {each}."


def platform_section(rows, level_key, pairs) -> list[str]:
    """Return the "Verdict per platform" lines for ``rows`` (from two platforms)."""
    platforms = ordered_levels([r.get("platform") or "engine" for r in rows])
    rows = [{**r, "platform": r.get("platform") or "engine"} for r in rows]
    match = ("distribution", "world_size", "platform")
    lines = ["## Verdict per platform", "",
             "Per pair of levels, distribution and platform: mean T90 (s) of the runs that reached "
             "90 %, their ratio, the two-sided Welch p and the verdict at p < 0.05; then whether the "
             f"platforms ({', '.join(platforms)}) agree.", ""]
    head = ["A", "B", "distribution", "world (m)", "platform", "n A", "n B", "censored A/B",
            "mean A (s)", "mean B (s)", "A / B", "p", "verdict"]
    body, agree = [], []
    for a, b in pairs:
        by_x, ratios = {}, {}
        for c in compare(rows, a, b, level_key, match):
            ratio = c["mean_a"] / c["mean_b"] if c["mean_a"] and c["mean_b"] else None
            v = _verdict(c, a, b)
            body.append([a, b, c["distribution"], c["world_size"], c["platform"], c["n_a"], c["n_b"],
                         f"{c['c_a']}/{c['c_b']}", _f(c["mean_a"]), _f(c["mean_b"]), _f(ratio, 3),
                         _p(c["p"]), v])
            by_x.setdefault((c["distribution"], c["world_size"]), {})[c["platform"]] = v
            ratios.setdefault((c["distribution"], c["world_size"]), {})[c["platform"]] = ratio
        for x, verdicts in by_x.items():
            agree.append(f"- {a} vs {b}, {x[0]} ({x[1]} m): " + _agreement(verdicts, ratios[x], platforms))
    lines += ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in body] + [""] + agree + [""]
    if len(platforms) == 2:
        lines += [f"### The same times on both platforms? ({platforms[1]} against {platforms[0]})", "",
                  "Per level and distribution, two-sided Welch test of the T90 on one platform "
                  "against the other.", ""]
        head = ["level", "distribution", "world (m)", f"mean {platforms[1]} (s)", f"mean {platforms[0]} (s)",
                "ratio", "p", "significant"]
        body = []
        for level in ordered_levels([r.get(level_key) for r in rows]):
            sel = [r for r in rows if r.get(level_key) == level]
            for c in compare(sel, platforms[1], platforms[0], "platform", ("distribution", "world_size")):
                ratio = c["mean_a"] / c["mean_b"] if c["mean_a"] and c["mean_b"] else None
                body.append([level, c["distribution"], c["world_size"], _f(c["mean_a"]), _f(c["mean_b"]),
                             _f(ratio, 3), _p(c["p"]),
                             "n/a" if c["p"] is None else "yes" if c["significant"] else "no"])
        lines += ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in body] + [""]
    return lines
