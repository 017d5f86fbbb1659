"""repatt-swarm's one-line summary says what the run measured (issue 33): T90, or the time per band.

Experiment 5 (one robot, a static source, no targets) has no T90: its line read
"two_clusters ... T90 censored at 1000.0 s; delivered 0/0".  Here :func:`report` prints the
line of a summary object (no world needed without --snapshot and --summary).
"""
from argparse import Namespace

from repatt_ros.tools.experiments.definitions import load_experiment
from repatt_ros.tools.swarm.summary import outcome, report, WallTimes

ARGS = Namespace(snapshot=None, summary=None, json=False, record=None)
TIMES = WallTimes(begin=0.0, start=2.0, end=12.0)


def _summary(**kw):
    base = {"t90": None, "censored": True, "delivered": 0, "total_targets": 0, "sim_time": 1000.0,
            "band_edges": [0.5, 1.0, 2.0], "band_fractions": [0.047, 0.163, 0.334, 0.456],
            "mode": "composed", "startup_s": 2.0, "real_time_factor": 100.0}
    return {**base, **kw}


def _exp5_params():
    exp = load_experiment("exp5_source_localisation")
    return exp.params(next(c for c in exp.cells() if c.key.endswith("rep_att")))


def test_a_run_without_targets_speaks_of_the_time_per_band(capsys):
    params = _exp5_params()
    report(ARGS, params, None, _summary(), TIMES)
    line = capsys.readouterr().out.strip()
    assert line == ("selective_attraction, 1 robot (ROS 2 + pybullet, composed): 1000.0 s simulated, "
                    "time per distance band from the source: < 0.5 m 0.047, 0.5–1 m 0.163, 1–2 m 0.334, "
                    "> 2 m 0.456; wall 10.0 s + 2.0 s start-up (100.00x real time)")
    for word in ("T90", "censored", "delivered", "0/0", params.world.distribution):
        assert word not in line


def test_a_foraging_run_still_says_t90_and_the_delivered_count(capsys):
    params = load_experiment("exp5_source_localisation").params(
        load_experiment("exp5_source_localisation").cells()[0]).replace(world__robots=4)
    assert outcome(_summary(total_targets=8, delivered=7, t90=95.5, band_fractions=[]), params) == \
        "T90 95.5 s; delivered 7/8"
    assert outcome(_summary(total_targets=8, delivered=3, band_fractions=[]), params) == \
        "T90 censored at 1000.0 s; delivered 3/8"
    report(ARGS, params, None, _summary(total_targets=8, delivered=3, band_fractions=[]), TIMES)
    assert capsys.readouterr().out.startswith(f"random_walk / {params.world.distribution}, 4 robots (")
