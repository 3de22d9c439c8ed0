"""``pandahrc scenario list`` and ``pandahrc scenario run NAME ...``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from pandahrc.cli.argument_types import fraction, output_file
from pandahrc.cli.errors import CliError
from pandahrc.plant.sensing.profile import profile_names
from pandahrc.scenarios.loader import ScenarioError, list_scenarios, load_scenario

#: ``scenario run`` exit code when the robot ended the run in a reflex (the summary is written first)
EXIT_REFLEX = 3
#: ``scenario run`` exit code when the success rate fell below ``--min-success-rate`` (no reflex)
EXIT_SUCCESS_RATE = 4


def success_rate(summary: dict[str, Any]) -> float | None:
    """The run's fraction of cycles with a fresh command (else libfranka's last-100-cycle rate)."""
    rate = summary.get("success_rate_overall")
    return rate if rate is not None else summary.get("control_command_success_rate")


def cmd_list(args: argparse.Namespace) -> int:
    """Name, the sensing profile the scenario runs by default (its ``sensing`` key), description."""
    for name, desc in list_scenarios().items():
        sensing = load_scenario(name).get("sensing") or "ideal"
        print(f"{name:34s} {sensing:15s} {desc}")
    return 0


#: printed only by runs that have them (the nodes' chain): the loop's own speed without the
#: start-up, and the share of fresh commands over the whole run (``control_command_success_rate``
#: is libfranka's, over the last 100 cycles)
CHAIN_KEYS = ("chain_real_time_factor", "success_rate_overall")


def print_summary(summary: dict[str, Any]) -> None:
    keys = (
        "scenario",
        "mode",
        "seed",
        "sensing",
        "sim_duration",
        "wall_time",
        "real_time_factor",
        "chain_real_time_factor",
        "control_command_success_rate",
        "success_rate_overall",
        "digest",
    )
    for k in keys:
        if k in CHAIN_KEYS and k not in summary:
            continue
        v = summary.get(k)
        print(f"{k:30s} {v:.4g}" if isinstance(v, float) else f"{k:30s} {v}")
    for k in ("robot_mode", "reflexes", "recoveries", "reflex_errors"):  # runs with the robot
        if k in summary:
            print(f"{k:30s} {summary[k]}")
    print("metrics:")
    for k, v in (summary.get("metrics") or {}).items():
        text = f"{v:.6g}" if isinstance(v, float) else json.dumps(v, default=float)
        print(f"  {k:28s} {text}")


def cmd_run(args: argparse.Namespace) -> int:
    from pandahrc.scenarios.runner import run_scenario, write_summary

    implied_record = False  # the bag only because --output asked for "everything"
    if args.output:  # one folder: bag/, report/, summary.json (and what the scenario adds)
        out = Path(args.output)
        if args.record is None and not args.no_record and args.via != "direct":
            args.record = str(out / "bag")
            implied_record = True
        if args.record and Path(args.record).exists():
            raise CliError(f"{args.record} exists: remove it or choose another --output folder")
        args.report = args.report or (str(out / "report") if args.record else None)
        args.json = args.json or str(out / "summary.json")
        out.mkdir(parents=True, exist_ok=True)
    if args.report and not args.record:
        raise CliError("--report needs --record PATH (the report is made from the bag)")
    try:
        summary = run_scenario(
            args.name,
            mode=args.mode,
            seed=args.seed,
            overrides=args.set,
            record=args.record,
            progress=not args.quiet,
            output_dir=args.output,
            transport=args.transport,
            via=args.via,
            sensing=args.sensing,
        )
    except ScenarioError as exc:
        raise CliError(str(exc)) from None
    recorded = bool(args.record) and Path(args.record).exists()
    if args.record and not recorded:
        # a scenario that runs its control law offline (no ROS graph) has no topics to record
        summary["record"] = None
        args.report = None
    if args.min_success_rate is not None and success_rate(summary) is not None:
        summary["min_success_rate"] = args.min_success_rate
        summary["success_rate_below_min"] = success_rate(summary) < args.min_success_rate
    if args.json:  # before the report: a failing figure never costs the run's numbers
        write_summary(summary, args.json)
    if args.report:
        from pandahrc.report import make_report  # type: ignore[attr-defined]

        make_report(args.record, args.report)
        summary["report"] = args.report
        if args.json:
            write_summary(summary, args.json)
    if summary.get("headline"):  # a scenario's own short summary (teach_session)
        print("\n".join(summary["headline"]))
    else:
        print_summary(summary)
    if args.output:
        print(f"outputs in {args.output}/: " + ", ".join(_outputs(Path(args.output))))
    elif args.json:
        print(f"summary written to {args.json}")
    if args.record and not recorded:
        message = (
            f"scenario {args.name} runs its control law offline (no ROS nodes, no topics): "
            "it records no bag and makes no report"
        )
        if not implied_record:  # asked for by name: not done, so not a success
            raise CliError(f"--record {args.record}: {message}")
        print(f"note: {message}")
    if summary.get("ended_in_reflex"):
        events = summary.get("reflex_events") or [{}]
        cause = events[-1].get("cause", ", ".join(summary.get("reflex_errors") or []))
        raise CliError(f"scenario {args.name}: the robot ended in a reflex: {cause}", code=EXIT_REFLEX)
    if summary.get("success_rate_below_min"):
        raise CliError(
            f"scenario {args.name}: success rate {success_rate(summary):.4f} is below "
            f"--min-success-rate {args.min_success_rate}",
            code=EXIT_SUCCESS_RATE,
        )
    return 0


def _outputs(folder: Path) -> list[str]:
    out = []
    for item in sorted(folder.iterdir()):
        if item.is_dir():
            out.append(f"{item.name}/ ({sum(1 for _ in item.iterdir())} files)")
        else:
            out.append(item.name)
    return out


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("scenario", help="list and run scenarios")
    sub = p.add_subparsers(dest="scenario_cmd", required=True)
    sp = sub.add_parser("list")
    sp.set_defaults(func=cmd_list)
    sp = sub.add_parser("run")
    sp.add_argument("name")
    sp.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    sp.add_argument(
        "--transport",
        choices=("fast", "ordinary"),
        default=None,
        help="1 kHz message path of every node (default: $PANDAHRC_TRANSPORT or fast); "
        "same bytes, same digest",
    )
    sp.add_argument(
        "--via",
        choices=("nodes", "direct"),
        default=None,
        help="node-chain scenarios: the real nodes composed over DDS (nodes, default) or the same "
        "stages on the direct closed loop (direct); same seed, same digest",
    )
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument(
        "--sensing",
        choices=profile_names(),
        default=None,
        help="sensing profile of the plant (config/sensing/profiles.yaml); default: the scenario's "
        "'sensing' key, else ideal",
    )
    sp.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value (dotted path; value as YAML); repeatable",
    )
    sp.add_argument("--json", type=output_file, metavar="FILE", help="write the summary JSON here")
    sp.add_argument("--record", metavar="PATH", help="record every topic to an MCAP bag (directory)")
    sp.add_argument("--report", metavar="DIR", help="with --record: write report figures here")
    sp.add_argument(
        "--output",
        metavar="DIR",
        help="write everything into DIR: bag/ (MCAP), report/ (figures), summary.json",
    )
    sp.add_argument("--no-record", action="store_true", help="with --output: no bag (and no report)")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.add_argument(
        "--min-success-rate",
        type=fraction,
        metavar="RATE",
        help=f"exit {EXIT_SUCCESS_RATE} when the fraction of cycles with a fresh command is below RATE "
        f"(a run whose robot ended in a reflex exits {EXIT_REFLEX})",
    )
    sp.set_defaults(func=cmd_run)
