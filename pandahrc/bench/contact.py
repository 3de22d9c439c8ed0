"""``pandahrc bench contact``: Paper II's evaluation campaign on the simulated peg-in-hole task.

Simulates ``--episodes`` episodes (:mod:`pandahrc.experiments.contact.campaign`, each on the
direct closed loop or, ``--via nodes``, through the real nodes: collisions and cooperations across
the operator profiles of ``--profiles``, in free motion and while the peg is collided, operators
holding links from the hand to link 3), tunes the thresholds on the tuning split (28 collisions +
28 cooperations of one profile, :func:`pandahrc.experiments.contact.tuning.tune`: ``F_th`` from
the free-motion amplitude, then gamma / stop_rate; ``--no-tune`` keeps the scenario's values), and
reports on the evaluation episodes. Both classification modes are always evaluated (they only
replay the recorded signals); ``--method`` chooses which one fills the top-level keys.

JSON (fractions, seconds): ``via``, ``accuracy``, ``specificity``, ``sensitivity``, ``detection_rate``,
``false_detections`` (detections in free motion), ``detection_delay_mean`` / ``_std`` per class,
``confusion_matrix`` (rows: truth; columns: label or missed), ``per_profile_sensitivity``,
``step_time_median`` / ``step_time_p99`` (one :meth:`ContactDetector.step` with the sliding DFT)
and ``step_time_median_naive`` (the same with a full FFT of the window each step), the tuned
parameters, the tuning-split metrics and free-motion ``F_w`` maximum, the step-2 tuning table,
``methods`` (both modes; each with ``without_noise_margin``: the tuning with the paper's
no-false-detection criterion alone, :data:`pandahrc.experiments.contact.tuning.NOISE_MARGIN` 1), ``targets``
(:data:`TARGETS`: the paper's mean delays, 71 ms and 133 ms, and this suite's accuracy goals, met
or not) and ``wall_time`` / ``sim_time`` of the simulation.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.cli.argument_types import output_file, positive_int
from pandahrc.contact.detector import ContactDetector
from pandahrc.contact.parameters import MODES, ContactParameters
from pandahrc.experiments.contact.campaign import DEFAULT_SETUP, load_setup, plan_campaign, simulate
from pandahrc.experiments.contact.episode import EpisodeRecord
from pandahrc.experiments.contact.evaluation import record_spectrum, replay, score_episode
from pandahrc.experiments.contact.tuning import NOISE_MARGIN, evaluate, free_motion_amplitude, tune
from pandahrc.operator.profile import DEFAULT_PROFILES, load_profiles
from pandahrc.plant.sensing.profile import profile_names

TARGETS = {
    "accuracy": (">=", 0.95),
    "specificity": (">=", 0.97),
    "sensitivity": (">=", 0.92),
    "detection_delay_mean.collision": ("<=", 0.071),
    "detection_delay_mean.cooperation": ("<=", 0.133),
    "false_detections": ("<=", 0),
}


def step_times(
    records: list[EpisodeRecord], params: ContactParameters, naive: bool, samples: int
) -> np.ndarray:
    """Wall time of each :meth:`ContactDetector.step` over recorded signals [s]."""
    det = ContactDetector(params, naive=naive)
    out: list[float] = []
    clock = time.perf_counter_ns
    for rec in records:
        det.reset()
        for k in range(len(rec.time_ns)):
            t0 = clock()
            moment = None if rec.moment is None else rec.moment[k]
            det.step(int(rec.time_ns[k]), rec.force[k], rec.velocity[k], moment)
            out.append((clock() - t0) * 1e-9)
            if len(out) >= samples:
                return np.asarray(out)
    return np.asarray(out)


def _get(metrics: dict[str, Any], dotted: str) -> Any:
    node: Any = metrics
    for part in dotted.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def targets(metrics: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for key, (op, bound) in TARGETS.items():
        value = _get(metrics, key)
        met = value is not None and (value >= bound if op == ">=" else value <= bound)
        out[key] = {"value": value, "target": f"{op} {bound}", "met": bool(met)}
    return out


def _bare_criterion(
    records: list[EpisodeRecord],
    spectra: list[np.ndarray],
    base: ContactParameters,
    tuning: list[int],
    evaluation: list[int],
) -> dict[str, Any]:
    """The same tuning with Paper II's criterion alone (no free-motion detection on the tuning
    split, noise margin 1): its parameters and the evaluation split's metrics."""
    params, _ = tune(records, spectra, base.checked(), tuning, noise_margin=1.0)
    keys = ("accuracy", "specificity", "sensitivity", "false_detections", "detection_delay_mean")
    result = evaluate(records, spectra, params, evaluation)
    return {"parameters": params.as_dict(), "noise_margin": 1.0, **{k: result[k] for k in keys}}


def run(args: argparse.Namespace) -> dict[str, Any]:
    setup = load_setup(args.scenario, args.sensing)
    profiles = load_profiles(args.profiles)
    given = {k: v for k, v in (setup.get("params") or {}).items() if k != "mode"}
    base = ContactParameters.from_mapping(given)
    plan = plan_campaign(args.episodes, args.seed, list(profiles), args.tuning_profile)
    try:
        from tqdm import tqdm

        bar = tqdm(total=len(plan), desc="contact episodes", unit="ep", disable=args.quiet, file=sys.stderr)
        progress = bar.update
    except ImportError:  # pragma: no cover - tqdm is a dependency
        bar, progress = None, None
    records, wall = simulate(setup, plan, profiles, jobs=args.jobs, progress=progress, via=args.via)
    if bar is not None:
        bar.close()
    sim_time = float(sum(len(r.time_ns) for r in records) * base.h)
    spectra = [record_spectrum(r, base) for r in records]
    tuning = [i for i, p in enumerate(plan) if p.split == "tuning"]
    evaluation = [i for i, p in enumerate(plan) if p.split == "evaluation"]

    methods: dict[str, Any] = {}
    for mode in MODES:
        params = base.with_values(mode=mode).checked()
        grid: list[dict[str, Any]] = []
        if not args.no_tune:
            params, grid = tune(records, spectra, params, tuning)
        result = evaluate(records, spectra, params, evaluation)
        result["parameters"] = params.as_dict()
        result["tuning_split"] = evaluate(records, spectra, params, tuning)
        result["tuning_grid_size"] = len(grid)
        result["tuning_grid"] = grid
        result["tuning_free_motion_F_w_max"] = free_motion_amplitude(records, spectra, tuning)
        result["noise_margin"] = NOISE_MARGIN
        result["targets"] = targets(result)
        if not args.no_tune:
            result["without_noise_margin"] = _bare_criterion(
                records, spectra, base.with_values(mode=mode), tuning, evaluation
            )
        methods[mode] = result

    chosen = methods[args.method]
    params = ContactParameters(**chosen["parameters"])
    sample_records = [records[i] for i in evaluation[:6]]
    fast = step_times(sample_records, params, naive=False, samples=args.timing_samples)
    slow = step_times(sample_records, params, naive=True, samples=args.timing_samples)
    summary: dict[str, Any] = {
        "method": args.method,
        "via": args.via,
        "episodes": len(records),
        "seed": args.seed,
        "sensing": setup["plant"]["sensing"],
        "profiles_file": str(args.profiles or DEFAULT_PROFILES),
        "scenario_file": str(args.scenario or DEFAULT_SETUP),
        **{k: v for k, v in chosen.items() if k not in ("tuning_split",)},
        "tuning_split": chosen["tuning_split"],
        "step_time_median": float(np.median(fast)),
        "step_time_p99": float(np.percentile(fast, 99)),
        "step_time_max": float(np.max(fast)),
        "step_time_median_naive": float(np.median(slow)),
        "step_time_p99_naive": float(np.percentile(slow, 99)),
        "step_time_samples": int(fast.size),
        "methods": methods,
        "wall_time": wall,
        "sim_time": sim_time,
        "reflex_episodes": int(sum(r.reflex for r in records)),
        "split_episodes": {"tuning": len(tuning), "evaluation": len(evaluation)},
        "units": "fractions; seconds",
    }
    if args.episodes_json:
        detail = []
        for i, r in enumerate(records):
            scores = {}
            for mode, m in methods.items():
                events = replay(r, ContactParameters(**m["parameters"]), spectra[i])
                scores[mode] = score_episode(i, r, events).as_dict()
            detail.append(
                {
                    "spec": r.spec.as_dict(),
                    "info": r.info,
                    "split": plan[i].split,
                    "reflex": r.reflex,
                    "scores": scores,
                }
            )
        Path(args.episodes_json).write_text(json.dumps(detail, indent=1, default=float))
    return summary


def _fraction(value: float | None) -> str:
    """A metric of the printout; ``n/a`` for a class the evaluation split has no event of."""
    return "n/a" if value is None else f"{value:.3f}"


def _print(summary: dict[str, Any]) -> None:
    for mode, m in summary["methods"].items():
        p = m["parameters"]
        tuned = (
            f"gamma={p['gamma']}"
            if mode == "paper"
            else (f"stop_rate={p['stop_rate']} cos_collision={p['cos_collision']}")
        )
        print(
            f"[{mode}] F_th={p['F_th']} {tuned}  events {m['events']}  (tuning split free-motion F_w max "
            f"{m['tuning_free_motion_F_w_max']:.4f} N, noise margin {m['noise_margin']})"
        )
        print(
            f"  accuracy {_fraction(m['accuracy'])}  specificity {_fraction(m['specificity'])}  "
            f"sensitivity {_fraction(m['sensitivity'])}  detection rate {_fraction(m['detection_rate'])}  "
            f"false detections {m['false_detections']}"
        )
        d, s = m["detection_delay_mean"], m["detection_delay_std"]
        print(
            f"  delay collision {d['collision']} (std {s['collision']}) s, cooperation "
            f"{d['cooperation']} (std {s['cooperation']}) s"
        )
        print(f"  confusion {m['confusion_matrix']}")
        print(f"  per-profile sensitivity {m['per_profile_sensitivity']}")
        if "without_noise_margin" in m:
            w = m["without_noise_margin"]
            print(
                f"  without the noise margin: F_th={w['parameters']['F_th']}  "
                f"accuracy {_fraction(w['accuracy'])}  specificity {_fraction(w['specificity'])}  "
                f"sensitivity {_fraction(w['sensitivity'])}  false detections "
                f"{w['false_detections']}  delays {w['detection_delay_mean']}"
            )
    us = {k: summary[k] * 1e6 for k in ("step_time_median", "step_time_p99", "step_time_median_naive")}
    print(
        f"step time (sliding DFT) median {us['step_time_median']:.1f} us, "
        f"p99 {us['step_time_p99']:.1f} us; "
        f"naive FFT median {us['step_time_median_naive']:.1f} us"
    )
    print(
        f"simulated {summary['sim_time']:.1f} s in {summary['wall_time']:.1f} s wall "
        f"({summary['episodes']} episodes)"
    )


def handler(args: argparse.Namespace) -> int:
    try:
        summary = run(args)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    _print(summary)
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    print(f"wrote {path}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser("contact", help="Paper II contact detection/classification campaign")
    p.add_argument("--episodes", type=positive_int, default=200, help="number of simulated episodes")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profiles", default=None, help=f"operator profiles YAML (default {DEFAULT_PROFILES})")
    p.add_argument("--tuning-profile", default=None, help="profile of the tuning split (default: the first)")
    p.add_argument("--method", choices=MODES, default="paper", help="mode reported at the top level")
    p.add_argument(
        "--scenario",
        default=None,
        help=f"scenario YAML with task/scene/plant/params (default {DEFAULT_SETUP})",
    )
    p.add_argument("--no-tune", action="store_true", help="keep the scenario's F_th/gamma/stop_rate")
    p.add_argument(
        "--sensing",
        choices=profile_names(),
        default=None,
        help="sensing profile of the plant (default: the scenario's 'sensing' key, else ideal)",
    )
    p.add_argument("--jobs", type=positive_int, default=1, help="simulation worker processes")
    p.add_argument(
        "--via",
        choices=("direct", "nodes"),
        default="direct",
        help="each episode on the direct closed loop (default) or through the real nodes composed "
        "over DDS (one at a time); same seed, same records",
    )
    p.add_argument(
        "--timing-samples", type=positive_int, default=10000, help="detector steps timed per variant"
    )
    p.add_argument(
        "--episodes-json", type=output_file, default=None, help="also write per-episode specs and truth here"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", type=output_file, required=True, help="output JSON file")
    p.set_defaults(func=handler)
