"""``repatt-replay``: play, check, render and summarise an MCAP log of ``repatt-swarm --record``.

    repatt-replay summary run.mcap [--json] [--verify]
    repatt-replay check run.mcap [--robot K] [--set KEY=VALUE] [--seed N] [--json] [--verify]
    repatt-replay render run.mcap --out run.mp4|run.gif|DIR [--fps 10] [--every 1.0]
    repatt-replay play run.mcap [--rate 1] [--topics T ...] [--domain-id N]

``check`` exits 0 when the re-executed decisions equal the recorded ones for every
checked robot, 1 at a divergence (the first is reported: step, sim time, topic,
expected vs recorded), 3 when the log has a damaged chunk (its log-time range is named;
the check stops at its start).  Every chunk read is validated (CRC, decompression,
framing; :mod:`repatt_ros.tools.mcap.reading`): each damaged region is named once, one
warning line on stderr with its log-time range and byte offset, by every verb;
``summary``, ``render`` and ``play`` leave it out and exit 0 (``summary`` counts what is
readable).  A damaged message index loses nothing (its chunk is read whole): one warning
line, no other effect.  A truncated log is read up to its last complete record, with one
warning line on stderr.  A damaged metadata record (its ``crc32`` does not hold): one line,
exit 3.  Bad input: one line on stderr, exit status 2.  A verb reads and validates the
chunks it needs and trusts the summary section for the rest (``summary`` reads only a few
chunks); once it meets damage, or with ``--verify``, every chunk is checked whole and all
the damage named.  See docs/logs.md.
The logic is in :mod:`repatt_ros.tools.replay`.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import warnings

from repatt_ros.common.cli import OneLineParser, quiet_closed_stdout, stdout_closed
from repatt_ros.tools.mcap.reading import damage_warnings, DamagedLog, TruncatedLog
from repatt_ros.tools.replay.log import DamagedMetadata, open_reader, ReplayError

PROG = "repatt-replay"


def build_parser() -> OneLineParser:
    ap = OneLineParser(prog=PROG, description="Replay an MCAP log of a Rep-Att run.")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND",
                            parser_class=OneLineParser)

    p = sub.add_parser("play", help="republish the log onto ROS topics, with /clock")
    p.add_argument("log", metavar="LOG.mcap")
    p.add_argument("--rate", type=float, default=1.0,
                   help="1: real time by log time, 2: twice as fast, 0: as fast as possible")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: the environment's)")
    p.add_argument("--no-clock", action="store_true",
                   help="do not generate /clock from the log time (when /clock is not played)")
    p.add_argument("--wait-for-subscribers", type=float, default=1.0, metavar="S",
                   help="wait up to S s for every topic to have a subscriber (default 1)")
    p.add_argument("--queue", type=int, default=1000, help="publisher queue depth (default 1000)")
    p.add_argument("--ack-timeout", type=float, default=30.0, metavar="S",
                   help="at the end, wait up to S s for the subscribers to acknowledge every "
                        "message (default 30; it returns as soon as they have)")
    p.add_argument("--json", action="store_true")
    _verify_option(p)

    p = sub.add_parser("check", help="re-execute the controller on the recorded sensor streams")
    p.add_argument("log", metavar="LOG.mcap")
    p.add_argument("--robot", type=int, action="append", metavar="K",
                   help="robot index (repeatable; default: every robot)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="controller parameter over the recorded one, e.g. controller.p_base=0.01")
    p.add_argument("--seed", type=int, help="controller seed (default: the recorded one)")
    p.add_argument("--params-file", metavar="YAML",
                   help="controller parameters from a ROS 2 parameter file (a real robot's log "
                        "has no metadata), e.g. config/turtlebot2_real.yaml")
    p.add_argument("--lockstep", action=argparse.BooleanOptionalAction, default=None,
                   help="pairing of inputs and steps (default: as recorded, else lockstep)")
    p.add_argument("--plugin", action="append", default=[], metavar="PATH",
                   help="a plugin file the run used (its variant, keys: docs/extending.md); repeatable")
    p.add_argument("--json", action="store_true")
    _verify_option(p)

    p = sub.add_parser("render", help="draw the run frame by frame (mp4, gif or PNGs)")
    p.add_argument("log", metavar="LOG.mcap")
    p.add_argument("--out", required=True, metavar="run.mp4|run.gif|DIR")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second of the video")
    p.add_argument("--every", type=float, default=1.0, help="s of sim time between frames")
    p.add_argument("--dpi", type=int, default=110)
    p.add_argument("--json", action="store_true", help="one JSON object (the progress stays on stderr)")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    _verify_option(p)

    p = sub.add_parser("summary", help="topics, counts, duration, delivered over time")
    p.add_argument("log", metavar="LOG.mcap")
    p.add_argument("--rows", type=int, default=8, help="rows of delivered over time (default 8)")
    p.add_argument("--json", action="store_true")
    _verify_option(p)
    return ap


def _verify_option(p) -> None:
    p.add_argument("--verify", action="store_true",
                   help="check every chunk of the log whole (CRC, framing, message indexes) and name "
                        "all its damage; default: the chunks read, the summary section trusted")


def _one_line_warnings():
    """Show each distinct warning once, as one ``repatt-replay: warning: ...`` line on stderr."""
    seen = set()

    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if text not in seen:
            seen.add(text)
            sys.stderr.write(f"{PROG}: warning: {text}\n")
    return show


def _summary(args) -> int:
    from repatt_ros.tools.replay.summary import summarize  # lazy: start-up, each verb imports its own
    s = summarize(args.log, rows=args.rows, verify=args.verify)
    if args.json:
        print(json.dumps(s))
        return 0
    print(f"{args.log}: {s['messages']} messages on {len(s['topics'])} topics, "
          f"{s['duration_s']:.3f} s of log time"
          + (" (truncated: the recovered part)" if s["truncated"] else "")
          + (f" ({len(s['damaged'])} damaged chunk(s) left out)" if s["damaged"] else ""))
    width = max([len(t) for t in s["topics"]] + [5])
    print(f"  {'topic':<{width}}  {'count':>7}  type")
    for name, t in s["topics"].items():
        print(f"  {name:<{width}}  {t['count']:>7}  {t['type']}")
    if s["delivered"]:
        print("  delivered over time:")
        print(f"  {'t (s)':>10}  delivered")
        for t, n in s["delivered"]:
            print(f"  {t:>10.3f}  {n}")
    return 0


def _check(args) -> int:
    from repatt_ros.core.params import parse_override  # lazy: start-up, the core (numba) for check only
    from repatt_ros.tools.replay.checking import check
    overrides = dict(parse_override(s) for s in args.set)
    r = check(args.log, robots=args.robot, overrides=overrides, seed=args.seed,
              lockstep=args.lockstep, params_file=args.params_file, verify=args.verify)
    for key, res in r["robots"].items():
        if res["steps"] == 0 and res["match"]:
            raise _Bad(f"{args.log}: no complete control step of robot {key} in the log")
    if args.json:
        print(json.dumps(r))
    else:
        for key, res in r["robots"].items():
            ns = res["namespace"].lstrip("/")
            extra = f" ({res['unverified_steps']} without recorded decisions)" \
                if res["unverified_steps"] else ""
            if res["match"]:
                print(f"{ns}: {res['steps']} steps, decisions identical to the recording{extra}")
            else:
                d = res["first_divergence"]
                when = f"t = {d['time_s']:.3f} s" if d["time_s"] is not None else "t = ?"
                print(f"{ns}: diverges at step {d['step']} ({when}) on {d['topic']}: expected "
                      f"{json.dumps(d['expected'])}, recorded {json.dumps(d['recorded'])}; "
                      f"{res['divergent_steps']} of {res['steps']} steps differ{extra}")
                if res.get("unrecorded_steps"):
                    print(f"{ns}: the log lacks the controller's first {res['unrecorded_steps']} "
                          "steps (its /diagnostics step count is ahead of the log's odometry): the "
                          "recorder joined late, so the run cannot be re-executed from its start")
        if r["truncated"]:
            print("(truncated log: only the recovered part was checked)")
        for d in r["damaged"]:
            end = "end" if d["end_s"] is None else f"{d['end_s']:.3f}"
            until = "" if r["checked_until_s"] is None else \
                f"; checked up to t = {r['checked_until_s']:.3f} s only"
            print(f"damaged log: log time {d['start_s']:.3f}-{end} s (byte {d['offset']}) is "
                  f"unreadable ({d['reason']}){until}")
    if r["damaged"]:
        return 3
    return 0 if r["match"] else 1


def _render(args) -> int:
    from repatt_ros.tools.replay.rendering import render  # lazy: start-up, each verb imports its own
    r = render(args.log, args.out, fps=args.fps, every=args.every, dpi=args.dpi, progress=not args.quiet,
               verify=args.verify)
    if args.json:
        print(json.dumps(r))
    else:
        print(written_text(r))
    return 0


def written_text(r: dict) -> str:
    """Return the line naming what ``render`` wrote: the video, or the folder and its first and last PNG."""
    files = r["files"]
    if not files:
        return f"{r['out']}: no frame drawn, nothing written"
    if r["kind"] != "dir":
        return f"wrote {files[0]} ({r['frames']} frames, {r['kind']})"
    names = [os.path.basename(f) for f in (files[0], files[-1])]
    span = names[0] if len(files) == 1 else f"{names[0]} ... {names[1]}"
    return f"wrote {len(files)} PNG frames into {os.path.join(r['out'], '')}: {span}"


def _play(args) -> int:
    from repatt_ros.tools.replay.playback import play  # lazy: start-up, each verb imports its own
    r = play(args.log, rate=args.rate, topics=args.topics, clock=not args.no_clock,
             wait_for_subscribers=args.wait_for_subscribers, depth=args.queue,
             domain_id=args.domain_id, ack_timeout=args.ack_timeout, verify=args.verify)
    if args.json:
        print(json.dumps(r))
    else:
        print(f"played {r['messages']} messages on {r['topics']} topics "
              f"(+{r['clock']} /clock) in {r['duration_s']:.2f} s")
    return 0


class _Bad(Exception):
    """Bad input found by the CLI itself."""


def _name_damage(path) -> None:
    """Warn once per damaged region of the log (all of it validated): a verb stopped early names them too."""
    with open_reader(path) as log:
        damage_warnings(log, stacklevel=2, verify=True)


@quiet_closed_stdout
def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if getattr(args, "domain_id", None) is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    if args.command == "check":          # the recorded variant may be a plugin's
        from repatt_ros.core.run_params import preload_plugins  # lazy: start-up, only check reads params
        preload_plugins(argv, PROG)
    run = {"summary": _summary, "check": _check, "render": _render, "play": _play}[args.command]
    with warnings.catch_warnings():
        warnings.simplefilter("always", TruncatedLog)
        warnings.simplefilter("always", DamagedLog)
        warnings.showwarning = _one_line_warnings()
        try:
            return run(args)
        except DamagedMetadata as exc:
            _name_damage(args.log)          # every damaged region, as the other verbs name them
            sys.stderr.write(f"{PROG}: error: {exc}\n")
            return 3
        except (ReplayError, _Bad) as exc:
            sys.stderr.write(f"{PROG}: error: {exc}\n")
            return 2
        except OSError as exc:
            if stdout_closed(exc):
                raise                   # `| head`: quiet_closed_stdout ends the command
            sys.stderr.write(f"{PROG}: error: {exc.strerror or exc}"
                             f"{': ' + str(exc.filename) if exc.filename else ''}\n")
            return 2
        except KeyboardInterrupt:
            sys.stderr.write(f"{PROG}: interrupted\n")
            return 130
        except Exception as exc:
            if not _param_error(exc):
                raise
            sys.stderr.write(f"{PROG}: error: {exc}\n")
            return 2


def _param_error(exc: Exception) -> bool:
    """Return True for the core's ParamError (a bad --set; raised only once check imported the core)."""
    params = sys.modules.get("repatt_ros.core.params")
    return params is not None and isinstance(exc, params.ParamError)


if __name__ == "__main__":
    sys.exit(main())
