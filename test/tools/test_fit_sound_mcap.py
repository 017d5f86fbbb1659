"""repatt-fit-sound on MCAP logs (ROS messages): the same fit as the CSV of the same samples."""
import json
import math

import numpy as np
import pytest

from repatt_ros.tools.sound_fit import cli
from repatt_ros.tools.sound_fit import fit as sf
PAPER = {"a0": 140.5193, "alpha": 0.1193, "ae": 48.1824, "noise": 0.06}


def _run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _write_mcap(path, log, r, source, ns="/robot_0", theta=0.7):
    """Run ``r`` of ``log`` as an MCAP: odom and mic/intensity at each sample's time."""
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float32, String
    from repatt_ros.tools.mcap.log import McapRecorder

    m = log.run == r
    t0 = 1_000_000_000_000 * (r + 1)
    with McapRecorder(path) as rec:
        rec.write(f"{ns}/mic/intensity", Float32(data=1e6), t0 - 1)   # before any odom: dropped
        rec.write("/robot_9/state", String(data="searching"), t0)     # unrelated topic
        for t, d, a in zip(log.time[m], log.distance[m], log.intensity[m]):
            ns_t = t0 + int(round(t * 1e9))
            od = Odometry()
            od.pose.pose.position.x = source[0] + d * math.cos(theta)
            od.pose.pose.position.y = source[1] + d * math.sin(theta)
            rec.write(f"{ns}/odom", od, ns_t)                          # same time: "at or before"
            rec.write(f"{ns}/mic/intensity", Float32(data=float(a)), ns_t)


def test_mcap_gives_the_fit_of_the_csv(tmp_path, capsys):
    pytest.importorskip("rclpy")
    log = sf.synthesize(**PAPER, runs=2, seed=21, start_distance=6.0)     # 2 x 2401 samples
    log.intensity = log.intensity.astype(np.float32).astype(np.float64)  # what Float32 carries
    source = (-1.5, 0.25)
    mcaps = [tmp_path / f"run{r}.mcap" for r in range(2)]
    for r, p in enumerate(mcaps):
        _write_mcap(p, log, r, source)
    data = tmp_path / "same.csv"
    sf.write_csv(log, data)

    rc, out, err = _run([*mcaps, "--source-x", source[0], "--source-y", source[1], "--json"], capsys)
    assert rc == 0 and err == ""
    from_mcap = json.loads(out)
    rc, out, _ = _run([data, "--json"], capsys)
    from_csv = json.loads(out)
    assert from_mcap["n_points"] == from_csv["n_points"] == 4802 and from_mcap["n_runs"] == 2
    assert from_mcap["segments"] == from_csv["segments"] == 12
    for key in ("a0", "alpha", "ae", "a0_se", "alpha_se", "ae_se", "noise_ratio"):
        assert from_mcap[key] == pytest.approx(from_csv[key], rel=1e-9), key

    one = sf.load_mcap(mcaps[0], *source, robot_namespace="robot_0")   # explicit namespace
    assert one.n_points == 2401 and one.distance[0] == pytest.approx(6.0, abs=1e-12)
    assert one.time[0] == pytest.approx(1000.0) and one.time[-1] == pytest.approx(1060.0)

    rc, _, err = _run([mcaps[0], "--source-x", 0, "--source-y", 0, "--robot-namespace", "/robot_3"],
                      capsys)
    assert rc == 2 and "no topic /robot_3/mic/intensity" in err
    rc, _, err = _run([mcaps[0]], capsys)
    assert rc == 2 and "--source-x and --source-y" in err
    # source on the far side: the robot recedes, refused as out of order
    rc, _, err = _run([mcaps[0], "--source-x", 10, "--source-y", 10], capsys)
    assert rc == 2 and "distance increases" in err
