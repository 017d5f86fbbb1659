"""The ReScience-style head of the reproduction report (issue 32 item 9).

One table of the [Re] / [¬Re] verdict per claim, the environment the committed tables
were run in (what their ``run_meta.json`` records, and the pinned packages of the
requirements files of ``make setup``), the commits of the runs, the commands that
regenerate every table and figure, and the deviations from the paper's method: every
[choice] the committed runs took (``deviations`` of ``config/claims.yaml``: the
[choice]s of ``config/params.yaml``, where the paper is silent or ambiguous, with their
defaults; :func:`deviation_problems` checks them against ``config/params.yaml``), and
the readings the report itself takes.  Everything is read from files of the repository,
so the head, like the report, does not depend on the machine that writes it.
"""
from __future__ import annotations

import json
from pathlib import Path
import re

from repatt_ros.core.params import config_dir
from repatt_ros.tools.experiments.reproduction.checks import md_table

#: a claim's label -> its ReScience mark
MARKS = {"reproduced": "[Re]", "reproduced in part": "[Re] in part", "contradicted": "[¬Re]",
         "contradicted in part": "[¬Re] in part", "not shown": "[?] not decided", "untested": "untested"}
#: the packages whose pins the environment names (requirements.txt, requirements-ros.txt)
PINNED = ("numpy", "numba", "scipy", "matplotlib", "pybullet", "mcap", "ros-jazzy-rclpy",
          "ros-jazzy-common-interfaces", "ros-jazzy-rmw-fastrtps-cpp")
#: the experiments whose tables the report reads, in the order `make experiments` runs them
EXPERIMENTS = ("exp1_idealised", "exp2_noise_queue", "exp3_realistic_sound", "exp4_large_world",
               "exp5_source_localisation", "sens_choices", "exp7_robustness", "sens_q1", "sens_gd",
               "precision")
#: readings the report takes where the paper's text allows two (not parameters of a run)
READINGS = [
    ("C3: the Global Detector", "every robot sees the nearest remaining target (`world.target_claims: "
     "false`)", "the other reading, claimed targets, is a row of C3's table of readings"),
    ('C5: "at most 39.30 % worse than noiseless"', "100 (T_noisy / T_noiseless - 1)",
     "the other reading, 100 (1 - T_noiseless / T_noisy), is tabulated in C5"),
    ('C5: "beats Random Walk by"', "100 (1 - T_noisy / T_RW), the normalised reading of the paper's "
     "figures", "-"),
    ("T90", "simulated time until 90 % of the targets are at the nest; a run without it by the cap is "
     "censored, kept as survival data", "SPEC section 7"),
    ("repetitions", "30 per cell (the paper's), new seeds per experiment; the layouts are one fixed draw "
     "per distribution", "exp7_robustness redraws them"),
]


def mark(label: str) -> str:
    """Return the ReScience mark of a claim's label ("[Re] in part", ...)."""
    return MARKS.get(label.split(";")[0].strip(), label)


def _root(reports_dir) -> Path:
    return config_dir().parent if reports_dir is None else Path(reports_dir).resolve().parent


def pins(root: Path) -> dict:
    """Return {package: version} pinned in the requirements files under ``root`` (those of :data:`PINNED`)."""
    out = {}
    for name in ("requirements.txt", "requirements-ros.txt"):
        path = root / name
        if not path.is_file():
            continue
        for line in path.read_text().splitlines():
            m = re.match(r"^([A-Za-z0-9_.-]+)==(\S+)", line.strip())
            if m and m.group(1) in PINNED:
                out[m.group(1)] = m.group(2)
    return out


def sessions(reports_dir) -> list[tuple[str, dict]]:
    """[(table, last session of its run_meta.json)] of every table of :data:`EXPERIMENTS` that has one."""
    out = []
    for name in EXPERIMENTS + ("exp5_ros",):
        path = Path(reports_dir) / name / "run_meta.json"
        if path.is_file():
            meta = json.loads(path.read_text())
            out.append((name, (meta.get("sessions") or [{}])[-1]))
    return out


def choices(params: Path | None = None) -> list[tuple[str, str, str]]:
    """[(key, default, options and meaning)] of every line of ``config/params.yaml`` marked [choice]."""
    params = params or config_dir() / "params.yaml"
    out, section, last = [], "", None
    for line in params.read_text().splitlines():
        top = re.match(r"^([a-z_]+):\s*(#.*)?$", line)
        if top:
            section, last = top.group(1), None
            continue
        m = re.match(r"^  ([a-z_0-9]+):\s*([^#]*?)\s*#\s*(.*)$", line)
        more = re.match(r"^\s+#\s*(.*)$", line)
        if m:
            last = [f"{section}.{m.group(1)}", m.group(2), m.group(3)]
        elif more and last is not None:
            last[2] += " " + more.group(1)          # a comment continued on the next line
        else:
            last = None
            continue
        if "[choice]" in last[2]:
            out = [x for x in out if x[0] != last[0]]
            what = " ".join(last[2].replace("[choice]", "").split()).strip(" :;,")
            what = re.sub(r"\s+([:;,])", r"\1", what).replace(" | ", " or ")       # no table pipes
            out.append((last[0], last[1], what))
    return out


def deviation_problems(deviations, params: Path | None = None) -> list[str]:
    """Name every declared deviation that is no [choice] of ``config/params.yaml`` or has another default."""
    now = {k: v for k, v, _ in choices(params)}
    out = []
    for d in deviations or []:
        if d["key"] not in now:
            out.append(f"{d['key']}: no [choice] of config/params.yaml")
        elif str(d["default"]) != now[d["key"]]:
            out.append(f"{d['key']}: default {d['default']} here, {now[d['key']]} in config/params.yaml")
    return out


def header_lines(results, sources, rules_hash: str, reports_dir=None, deviations=()) -> list[str]:
    """Return the head of the report: verdicts as [Re] / [¬Re], environment, commits, commands, deviations."""
    lines = ["## [Re] summary", "",
             "In the manner of ReScience C: each claim's verdict as [Re] (reproduced), [¬Re] "
             "(contradicted), in part where only some of its parts are, [?] where no test decided it; the "
             "label and the rules behind it are in the sections below (rules sha256 "
             f"`{rules_hash[:16]}`).", ""]
    body = [[r["id"], r["title"], f"**{mark(r['verdict'])}**", r["verdict_text"],
             "; ".join(f"{n}: {v}" for (n, _), v in zip(r["parts"], r["part_verdicts"]))] for r in results]
    lines += md_table(["claim", "statement", "[Re]", "label", "parts"], body) + [""]
    root = _root(reports_dir)
    sess = sessions(reports_dir or root / "reports")
    lines += ["### Environment", "",
              "What the runs recorded (`run_meta.json` of each table) and the versions pinned by the "
              "requirements files `make setup` installs (`requirements.txt`, `requirements-ros.txt`). The "
              "runs record neither the operating system nor the CPU model.", ""]
    pythons = sorted({str(s.get("python")) for _, s in sess if s.get("python")})
    machines = sorted({f"{s.get('machine')}, {s.get('cores')} cores" for _, s in sess if s.get("machine")})
    body = [["Python", ", ".join(pythons) or "not recorded", "run_meta.json"],
            ["machine", "; ".join(machines) or "not recorded", "run_meta.json"],
            ["operating system", "not recorded", "-"],
            ["CPU model", "not recorded (`reports/exp5_ros/README.md` names a 2-core AMD EPYC VM for "
             "that run)", "-"]]
    body += [[k, v, "requirements-ros.txt" if k.startswith("ros-") else "requirements.txt"]
             for k, v in pins(root).items()]
    lines += md_table(["item", "version", "from"], body) + [""]
    lines += ["### Commits", "",
              "Every table records the commit of the code that ran it (its rows' `commit`, clean trees: the "
              "Sources section). This report is written by the code of the commit that holds it, from those "
              "tables; regenerated from them it is the same file (`test/tools/test_reproduction.py`).", ""]
    commits = {}
    for s in sources:
        if s.get("commit") and s.get("commit") != "-":
            commits.setdefault(s["commit"], []).append(s["name"])
    lines += md_table(["commit of the runs", "tables"],
                      [[f"`{c}`", ", ".join(f"`{n}`" for n in names)] for c, names in commits.items()]) + [""]
    lines += ["### Commands", "",
              "From a checkout after `make setup` (the venv's `repatt-experiments`):", "",
              "| what | command |", "|---|---|",
              "| every table, then every report and this one (runs only what a table lacks) | "
              "`make experiments` |"]
    for name in EXPERIMENTS:
        lines.append(f"| `reports/{name}/` (table, then its report and figures) | "
                     f"`repatt-experiments run {name} && repatt-experiments report {name}` |")
    lines += ["| `reports/exp5_ros/` (the ROS 2 stack) | `repatt-experiments run exp5_source_localisation "
              "--platform ros --out reports/exp5_ros && repatt-experiments report exp5_source_localisation "
              "--platform ros --out reports/exp5_ros --beside reports/exp5_source_localisation` |",
              "| this report, its figures and the README's verdicts | `repatt-experiments reproduce` |",
              "| one figure of this report | the command under it (section Figures) |", ""]
    lines += ["### Deviations from the paper's method", "",
              "Every [choice] the committed runs took (`deviations` of `config/claims.yaml`, the [choice]s "
              "of `config/params.yaml`): where the paper is silent or ambiguous, the project chose the "
              "default given (SPEC marks each one; the sensitivity studies `sens_choices`, `sens_q1` and "
              "`sens_gd` vary them), then the readings this report takes where the paper's text allows "
              "two.", ""]
    body = [[f"`{d['key']}`", f"`{d['default']}`", d.get("meaning") or "-"] for d in deviations]
    lines += md_table(["[choice]", "default", "options, meaning"], body) + [""]
    lines += md_table(["reading", "taken here", "the other"], [list(x) for x in READINGS]) + [""]
    return lines
