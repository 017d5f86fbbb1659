"""repatt-mic: the microphone readings of a WAV file, without ROS.

``repatt-mic analyse FILE.wav [--bands 1000:400,3000:400] [--period S] [--gain G] [--csv | --json]``
prints one row per control period, computed by :mod:`repatt_ros.core.mic_analysis`, the
code ``mic_driver_node`` runs.  CSV columns (units): ``index``, ``t_start``,
``t_end`` (s), ``rms`` (full scale), ``intensity`` (gain * rms), ``intensity_db``
(dBFS), ``repulsion`` and ``attraction`` (gain * band rms, with ``--bands``),
``clip_fraction`` (0..1), ``clipped``, ``silent`` (0/1).  ``--json`` prints one
object: ``file``, ``sample_rate``, ``channels``, ``period``, ``gain``, ``bands``,
``summary`` and ``readings`` (a list of rows as above).  Clipped or silent
periods are also counted in a warning line on stderr.  Bad input (missing file,
not a WAV, bad band spec) is one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys

from repatt_ros.common.cli import OneLineParser, quiet_closed_stdout
from repatt_ros.core import mic_analysis as ma


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def _nonnegative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def _bands(text: str):
    try:
        return ma.parse_bands(text)
    except ma.BandError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> OneLineParser:
    parser = OneLineParser(prog="repatt-mic", description="Microphone readings of Rep-Att robots.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    an = sub.add_parser("analyse", help="per-period readings of a WAV file",
                        description="Per-control-period intensity of a WAV file (no ROS).")
    an.add_argument("file", metavar="FILE.wav")
    an.add_argument("--bands", type=_bands, default=(), metavar="REP:WIDTH,ATT:WIDTH",
                    help="repulsion and attraction bands, centre:width in Hz (e.g. 1000:400,3000:400)")
    an.add_argument("--period", type=_positive, default=None, metavar="S",
                    help="control period in s (default 1 / robot.control_rate of params.yaml)")
    an.add_argument("--gain", type=_positive, default=1.0,
                    help="calibration: intensity = gain * RMS (full-scale units; default 1)")
    an.add_argument("--silence-threshold", type=_nonnegative, default=ma.SILENCE_THRESHOLD,
                    metavar="RMS", help=f"full-scale RMS below which a period is silent "
                                        f"(default {ma.SILENCE_THRESHOLD:g})")
    fmt = an.add_mutually_exclusive_group()
    fmt.add_argument("--csv", dest="format", action="store_const", const="csv",
                     help="CSV, one row per period (the default)")
    fmt.add_argument("--json", dest="format", action="store_const", const="json",
                     help="one JSON object with the readings and a summary")
    an.set_defaults(format="csv")
    return parser


def _fmt(value) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.9g}"
    return str(value)


def analyse(args, out=None) -> int:
    out = sys.stdout if out is None else out
    try:
        cfg, samples, readings = ma.analyse_file(args.file, period=args.period, gain=args.gain,
                                                 bands=args.bands,
                                                 silence_threshold=args.silence_threshold)
    except ValueError as exc:   # WavError, BandError, too short a period
        sys.stderr.write(f"repatt-mic analyse: error: {exc}\n")
        return 2
    names = [b.name for b in cfg.bands]
    rows = [r.as_row(names) for r in readings]
    if args.format == "json":
        json.dump({
            "file": str(args.file), "sample_rate": cfg.sample_rate, "channels": samples.shape[1],
            "period": cfg.period, "gain": cfg.gain,
            "bands": {b.name: {"centre_hz": b.centre_hz, "width_hz": b.width_hz} for b in cfg.bands},
            "summary": ma.summary(readings), "readings": rows,
        }, out, indent=1)
        out.write("\n")
    else:
        fields = ["index", "t_start", "t_end", "rms", "intensity", "intensity_db", *names,
                  "clip_fraction", "clipped", "silent"]
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(fields)
        for row in rows:
            writer.writerow([_fmt(row[f]) for f in fields])
    s = ma.summary(readings)
    if s["clipped_periods"] or s["silent_periods"]:
        sys.stderr.write(f"repatt-mic analyse: warning: {args.file}: {s['clipped_periods']} of {s['periods']}"
                         f" periods clipped, {s['silent_periods']} silent\n")
    return 0


@quiet_closed_stdout
def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return analyse(args)   # the only subcommand (argparse requires one)


if __name__ == "__main__":
    sys.exit(main())
