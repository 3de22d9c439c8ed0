"""``pandahrc bag record|play|info``: the ``ros2 bag`` verbs on our own MCAP recorder/player.

Exit codes: 0 success; 1 the bag is damaged (truncated / no summary) and only the part before
the damage was used; 2 bad input (missing path, not MCAP, unknown type, topic filter matching
nothing, bad option). Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

from pandahrc.bags.errors import BagError
from pandahrc.cli.argument_types import non_negative_float, positive_float
from pandahrc.cli.errors import fail

EXIT_DAMAGED = 1
EXIT_BAD_INPUT = 2


def _guarded(handler: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Turn expected failures into one stderr line and an exit code."""

    def run(args: argparse.Namespace) -> int:
        try:
            return handler(args)
        except BagError as exc:
            return fail(str(exc), EXIT_BAD_INPUT)
        except OSError as exc:
            return fail(f"{exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), EXIT_BAD_INPUT)
        except KeyboardInterrupt:
            return 130

    run.__doc__ = handler.__doc__
    return run


def _damaged(note: str) -> int:
    return fail(f"bag is damaged, used what is readable before the damage: {note}", EXIT_DAMAGED)


def _configure_dds(shared_memory: bool = True) -> None:
    from pandahrc.ros.environment import configure_dds_environment

    configure_dds_environment(shared_memory=shared_memory)


def run_record(args: argparse.Namespace) -> int:
    """``bag record -o PATH [TOPIC ... | --all] [--exclude REGEX] [--duration S] [--use-sim-time]
    [--no-shared-memory]``."""
    if args.all and args.topics:
        raise BagError("give topics or --all, not both")
    if not args.all and not args.topics:
        raise BagError("nothing to record: give topic names or --all")
    if args.duration is not None and not args.duration > 0:
        raise BagError(f"--duration must be > 0 s, got {args.duration}")
    _configure_dds(shared_memory=not args.no_shared_memory)
    from pandahrc.bags.recorder import record

    stats = record(
        args.output,
        topics=None if args.all else list(args.topics),
        exclude=args.exclude,
        duration=args.duration,
        use_sim_time=args.use_sim_time,
    )
    print(stats.summary_line())
    return 0


def run_info(args: argparse.Namespace) -> int:
    """``bag info PATH``."""
    from pandahrc.bags.info import bag_info, format_info

    info = bag_info(args.path)
    print(format_info(info))
    if info.damage:
        sys.stdout.flush()
        return _damaged(info.damage)
    return 0


def run_play(args: argparse.Namespace) -> int:
    """``bag play PATH [--rate R] [--clock [HZ]] [--topics ...] [--remap a:=b ...] [--loop]
    [--start-offset S]``."""
    from pandahrc.bags.player import parse_remaps, play

    remap = parse_remaps(args.remap)
    _configure_dds()
    stats = play(
        args.path,
        rate=args.rate,
        clock_hz=args.clock,
        topics=args.topics,
        remap=remap,
        loop=args.loop,
        start_offset=args.start_offset,
        wait_for_subscribers=args.wait_for_subscribers,
    )
    if stats.skipped:
        by_type: dict[str, list[str]] = {}
        for topic, type_name in sorted(stats.skipped.items()):
            by_type.setdefault(type_name, []).append(topic)
        print(
            "pandahrc bag play: not played (message type not installed): "
            + "; ".join(f"{', '.join(topics)} ({type_name})" for type_name, topics in by_type.items()),
            file=sys.stderr,
        )
    print(
        f"played {stats.message_count} messages on {len(stats.counts)} topics in {stats.wall_s:.3f} s"
        + (f" ({stats.loops} loops)" if stats.loops > 1 else "")
        + (f", {stats.clock_messages} /clock" if stats.clock_messages else "")
    )
    if stats.damage:
        sys.stdout.flush()
        return _damaged(stats.damage)
    return 0


def register(subparsers: Any) -> None:
    """Add the ``bag`` verb (``record``, ``play``, ``info``) to the ``pandahrc`` parser."""
    bag = subparsers.add_parser(
        "bag",
        help="record, play and inspect MCAP bags (ros2 bag equivalent)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = bag.add_subparsers(dest="bag_command", required=True, metavar="{record,play,info}")

    rec = sub.add_parser("record", help="record topics into a bag (rosbag2-compatible MCAP)")
    rec.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="PATH",
        help="bag directory (PATH/PATH_0.mcap + metadata.yaml) or a file ending in .mcap",
    )
    rec.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    rec.add_argument("-a", "--all", action="store_true", help="record every (non-hidden) topic")
    rec.add_argument("-x", "--exclude", metavar="REGEX", help="skip topics matching this regular expression")
    rec.add_argument("--duration", type=positive_float, metavar="S", help="stop after S seconds (wall time)")
    rec.add_argument("--use-sim-time", action="store_true", help="log_time = latest /clock (simulated time)")
    rec.add_argument(
        "--no-shared-memory",
        action="store_true",
        help="join over UDP on 127.0.0.1 only: starting while the robot moves holds no running node's "
        "writes (a shared-memory join can, for ~1/3 s); each recorded message costs its publisher a send",
    )
    rec.set_defaults(func=_guarded(run_record))

    ply = sub.add_parser("play", help="republish a bag with its recorded timing")
    ply.add_argument("path", metavar="PATH")
    ply.add_argument(
        "-r", "--rate", type=positive_float, default=1.0, metavar="R", help="playback speed factor"
    )
    ply.add_argument(
        "--clock",
        type=positive_float,
        nargs="?",
        const=40.0,
        default=None,
        metavar="HZ",
        help="publish /clock with the bag time (default 40 Hz); the recorded /clock is then not replayed",
    )
    ply.add_argument("--topics", nargs="+", action="extend", metavar="TOPIC", help="play only these topics")
    ply.add_argument("--remap", nargs="+", action="extend", metavar="FROM:=TO", help="rename topics")
    ply.add_argument("-l", "--loop", action="store_true", help="play again and again")
    ply.add_argument(
        "--start-offset",
        type=non_negative_float,
        default=0.0,
        metavar="S",
        help="start S seconds after the bag start",
    )
    ply.add_argument(
        "--wait-for-subscribers",
        type=non_negative_float,
        default=2.0,
        metavar="S",
        help="before playing, wait up to S seconds until every topic has a subscriber "
        "(DDS discovery of a new process can take 1-3 s; default 2)",
    )
    ply.set_defaults(func=_guarded(run_play))

    inf = sub.add_parser("info", help="duration, start/end and per-topic counts of a bag")
    inf.add_argument("path", metavar="PATH")
    inf.set_defaults(func=_guarded(run_info))
