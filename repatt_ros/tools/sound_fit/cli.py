"""``repatt-fit-sound``: fit the sound model (eq 4) and its noise (eq 5) to logged data.

    repatt-fit-sound runs.csv --plot fit.png --out sound.yaml
    repatt-fit-sound run1.mcap run2.mcap --source-x -1.5 --source-y 0 --json
    repatt-fit-sound recordings/ --json
    repatt-fit-sound --synthesize fake.csv --runs 5 --seed 1 [--a0 .. --alpha .. --ae .. --noise ..]

Inputs are CSV files (header ``run,time,distance,intensity``; ``run`` optional;
s, m, microphone units) or MCAP logs (distance from ``<ns>/odom`` to the source at
``--source-x``, ``--source-y`` in the odometry frame, intensity from
``<ns>/mic/intensity``); a folder stands for every ``.csv`` and ``.mcap`` file under it
(sorted by path); each file, and each ``run`` of a CSV, is one run.  Within
a run the distance must be non-increasing in time (the robot approaches the
source; ``--order-tolerance`` m allows for odometry jitter).  The noise ratio is
SPEC section 6 item 6: per run, 1 m segments, a line fitted to each, the mean of
residual std / segment mean intensity.  See :mod:`repatt_ros.tools.sound_fit.fit`.

``--out FILE.yaml`` writes ``signal: {a0, alpha, ambient, noise_std}`` (a partial
params file: ``repatt-sim --config FILE.yaml --comm noisy_sound``); ``--plot
FILE.png`` the data, the fit and the per-segment ratios; ``--json`` one JSON object
(``a0 alpha ae a0_se alpha_se ae_se noise_ratio noise_ratio_se rmse n_points n_runs
segments segment_length errors``).  ``--synthesize OUT.csv`` writes a log like
the paper's experiment (15 m to 0 at 0.1 m/s, 40 Hz; defaults of --a0, --alpha,
--ae, --noise from config/params.yaml).  Bad input: one line on stderr, exit 2.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import shlex
import sys
import warnings

from repatt_ros.common.cli import OneLineParser, quiet_closed_stdout, stdout_closed
from repatt_ros.core.params import load_params, ParamError
from repatt_ros.tools.sound_fit import fit as sf
PROG = "repatt-fit-sound"


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog=PROG, description="Fit A0, alpha, Ae of eq 4 and the noise of eq 5 "
                       "to logged (distance, intensity) samples.")
    ap.add_argument("inputs", nargs="*", metavar="FILE",
                    help="CSV (run,time,distance,intensity) or MCAP log, or a folder of them; "
                    "one or more")
    ap.add_argument("--source-x", type=float, help="source x in the odom frame, m (MCAP input)")
    ap.add_argument("--source-y", type=float, help="source y in the odom frame, m (MCAP input)")
    ap.add_argument("--robot-namespace", help="e.g. /robot_0 (MCAP input; default: the one "
                    "namespace with a */mic/intensity topic)")
    ap.add_argument("--intensity-topic", default=sf.INTENSITY_TOPIC,
                    help=f"intensity topic under the namespace (default {sf.INTENSITY_TOPIC}; "
                    "e.g. mic/attraction for a world_node log)")
    ap.add_argument("--order-tolerance", type=float, default=0.0,
                    help="m a distance may rise between samples of a run (default 0)")
    ap.add_argument("--segment", type=float, default=1.0, help="segment length of the noise, m (1)")
    ap.add_argument("--min-segment-points", type=int, default=10,
                    help="fewest samples for a segment to count (10)")
    ap.add_argument("--errors", choices=sf.ERROR_MODES, default="robust",
                    help="standard errors: robust (sandwich, for eq 5's multiplicative noise; "
                    "default) or ols (curve_fit's)")
    ap.add_argument("--plot", metavar="FILE.png", help="plot of the data, the fit and the noise")
    ap.add_argument("--out", metavar="FILE.yaml", help="partial params file with the fitted model")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    syn = ap.add_argument_group("synthesis (testing)")
    syn.add_argument("--synthesize", metavar="OUT.csv", help="write a synthetic log and exit")
    syn.add_argument("--a0", type=float, help="A0 of eq 4 (default signal.a0)")
    syn.add_argument("--alpha", type=float, help="alpha of eq 4, 1/m (default signal.alpha)")
    syn.add_argument("--ae", type=float, help="Ae of eq 4 (default signal.ambient)")
    syn.add_argument("--noise", type=float, help="sigma of eq 5 (default signal.noise_std)")
    syn.add_argument("--runs", type=int, default=5, help="approaches (5)")
    syn.add_argument("--seed", type=int, default=0, help="random seed (0)")
    return ap


def _synthesize(args) -> int:
    if args.inputs:
        raise sf.SoundFitError("--synthesize writes a log: give no input files with it")
    p = load_params()
    values = {"a0": args.a0 if args.a0 is not None else p.get("signal.a0"),
              "alpha": args.alpha if args.alpha is not None else p.get("signal.alpha"),
              "ae": args.ae if args.ae is not None else p.get("signal.ambient"),
              "noise": args.noise if args.noise is not None else p.get("signal.noise_std")}
    log = sf.synthesize(**values, runs=args.runs, seed=args.seed)
    sf.write_csv(log, args.synthesize)
    if args.json:
        print(json.dumps({"synthesized": args.synthesize, **values, "runs": args.runs,
                          "seed": args.seed, "n_points": log.n_points}))
    else:
        print(f"wrote {args.synthesize}: {args.runs} run(s), {log.n_points} samples "
              f"(A0 {values['a0']:g}, alpha {values['alpha']:g} 1/m, Ae {values['ae']:g}, "
              f"noise {values['noise']:g}, seed {args.seed})")
    return 0


def input_files(paths) -> list[str]:
    """Return the input files: a file as given, a folder as every .csv and .mcap file under it."""
    files = []
    for path in paths:
        if Path(path).is_dir():
            found = sorted(str(f) for f in Path(path).rglob("*")
                           if f.suffix in (".csv", ".mcap") and f.is_file())
            if not found:
                raise sf.SoundFitError(f"{path}: a folder with no .csv or .mcap file under it")
            files.extend(found)
        else:
            files.append(path)
    return files


def load_inputs(args) -> sf.SoundLog:
    """All input files as one log (SoundFitError on bad input)."""
    if not args.inputs:
        raise sf.SoundFitError("no input files (give CSV or MCAP logs, or --synthesize OUT.csv)")
    logs = []
    for path in input_files(args.inputs):
        if sf.is_mcap(path):
            if args.source_x is None or args.source_y is None:
                raise sf.SoundFitError(f"{path} is an MCAP log: give the source position with "
                                       "--source-x and --source-y (m, odom frame)")
            logs.append(sf.load_mcap(path, args.source_x, args.source_y, args.robot_namespace,
                                     intensity_topic=args.intensity_topic,
                                     order_tolerance=args.order_tolerance))
        else:
            logs.append(sf.load_csv(path, order_tolerance=args.order_tolerance))
    return sf.combine(logs, args.order_tolerance)


def _text(out: dict) -> str:
    return "\n".join([
        f"A0    = {out['a0']:.6g} ± {out['a0_se']:.3g}",
        f"alpha = {out['alpha']:.6g} ± {out['alpha_se']:.3g} 1/m",
        f"Ae    = {out['ae']:.6g} ± {out['ae_se']:.3g}",
        f"noise ratio = {out['noise_ratio']:.4g} ± {out['noise_ratio_se']:.2g} "
        f"({out['segments']} segments of {out['segment_length']:g} m)",
        f"{out['n_points']} samples, {out['n_runs']} run(s), rmse {out['rmse']:.4g} "
        f"({out['errors']} standard errors)",
    ])


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    """Show a warning of the MCAP reader (a damaged chunk left out, a truncated log) as one line."""
    sys.stderr.write(f"{PROG}: warning: {' '.join(str(message).split())}\n")


@quiet_closed_stdout
def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        return _main(args, argv)


def _main(args, argv) -> int:
    try:
        if args.synthesize:
            return _synthesize(args)
        if args.order_tolerance < 0:
            raise sf.SoundFitError(f"--order-tolerance {args.order_tolerance}: must be >= 0 m")
        log = load_inputs(args)
        noise = sf.noise_ratio(log, args.segment, args.min_segment_points)
        result = sf.fit(log, errors=args.errors)
        if args.out:
            sf.write_yaml(args.out, result, noise, command=shlex.join([PROG, *argv]),
                          inputs=log.sources)
        if args.plot:
            sf.plot(log, result, noise, args.plot)
        out = sf.summary(result, noise)
        written = {str(f): what for f, what in ((args.out, "the fitted model, a partial params file"),
                                                (args.plot, "the plot")) if f}
        if args.json:
            print(json.dumps({**out, "written": list(written)}))
        else:
            print("\n".join([_text(out)] + [f"wrote {f} ({what})" for f, what in written.items()]))
    except (sf.SoundFitError, ParamError) as exc:
        sys.stderr.write(f"{PROG}: error: {exc}\n")
        return 2
    except OSError as exc:
        if stdout_closed(exc):
            raise                       # `| head`: quiet_closed_stdout ends the command
        sys.stderr.write(f"{PROG}: error: {exc.filename or ''}: {exc.strerror or exc}\n")
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
