"""repatt-fit-sound on a folder (issue 33): every .csv and .mcap under it, as if named one by one."""
import json

from repatt_ros.tools.sound_fit import cli
from repatt_ros.tools.sound_fit import fit as sf
PAPER = {"a0": 140.5193, "alpha": 0.1193, "ae": 48.1824, "noise": 0.06}


def _run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_a_folder_is_its_files(tmp_path, capsys):
    folder = tmp_path / "recordings"
    (folder / "day2").mkdir(parents=True)
    files = [folder / "a.csv", folder / "day2" / "b.csv"]
    for seed, path in enumerate(files):
        sf.write_csv(sf.synthesize(**PAPER, runs=2, seed=seed, start_distance=6.0), path)
    (folder / "notes.txt").write_text("not an input\n")
    rc, out, err = _run([folder, "--json"], capsys)
    assert rc == 0 and err == ""
    from_folder = json.loads(out)
    rc, out, _ = _run([*files, "--json"], capsys)
    assert rc == 0 and json.loads(out) == from_folder
    assert from_folder["n_runs"] == 4


def test_an_empty_folder_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    rc, out, err = _run([tmp_path / "empty", "--json"], capsys)
    assert rc == 2 and out == ""
    empty = tmp_path / "empty"
    assert err == f"repatt-fit-sound: error: {empty}: a folder with no .csv or .mcap file under it\n"
