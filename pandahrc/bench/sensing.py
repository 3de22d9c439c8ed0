"""``pandahrc bench sensing``: the calibration figures of every sensing profile, side by side.

Per profile (``--profiles``, default all of ``config/sensing/profiles.yaml``), JSON keys
``profiles.<name>.<figure>``:

* ``free_motion_band_amplitude`` [N]: per Cartesian axis, the largest band amplitude ``F_w``
  (Paper II Eq. 4's left side: the sliding DFT of the estimated force over N samples, bins in
  [w_min, w_max], at the Paper II settings of ``contact_peg_collision``) over ``free`` episodes of
  the contact campaign (the peg task's free-motion trajectories, before anything touches the robot:
  :func:`pandahrc.experiments.contact.evaluation.untouched_mask`), and its maximum
  over the axes, ``free_motion_band_amplitude_max``. Paper II's F_th = 0.85 N is the smallest
  threshold with no false detection in free motion, so on the real robot this maximum is just
  below 0.85 N (``paper``).
* ``friction_std_near_zero`` / ``friction_std_elsewhere`` [Nm]: Paper I Exp. 4 / Fig. 8, the
  Eq. 24 friction estimate's std on joint 3 near zero velocity and elsewhere
  (``stiction_friction_dispersion``; paper 0.13 / 0.03 Nm).
* ``estimate_error`` per configuration: the robot held still by its joint velocity controller,
  the mean norm of the estimated force's error against the ground truth [N], first in free space
  (``static``: nothing touches the robot, the error is the estimate) and then with a known 10 N
  push on the hand (``push``), on the direct closed loop
  (:func:`pandahrc.experiments.sensing.estimate_error`).

These are the figures the ``panda_measured`` profile is calibrated on (the first two; the third
is a prediction to compare with the free-space bias users of the real robot report).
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
from pandahrc.plant.sensing.profile import profile_names, profile_sources

PAPER = {
    "free_motion_band_amplitude_max": "< 0.85 (F_th, smallest with no false detection)",
    "friction_std_near_zero": 0.13,
    "friction_std_elsewhere": 0.03,
}


def free_motion_band(sensing: str, episodes: int, seed: int) -> dict[str, Any]:
    """Largest free-motion ``F_w`` per axis over ``episodes`` free episodes of the contact campaign."""
    from pandahrc.contact.parameters import ContactParameters
    from pandahrc.experiments.contact.campaign import load_setup, make_world
    from pandahrc.experiments.contact.episode import EpisodeSpec, run_episode
    from pandahrc.experiments.contact.evaluation import record_spectrum, untouched_mask

    setup = load_setup(None, sensing)
    params = ContactParameters.from_mapping(
        {k: v for k, v in (setup.get("params") or {}).items() if k != "mode"}
    ).checked()
    world = make_world(setup)
    rng = np.random.default_rng(seed)
    peak = np.zeros(3)
    per_episode = []
    for i in range(episodes):
        spec = EpisodeSpec(
            kind="free",
            trajectory=("ideal", "approach")[i % 2],
            start=i % len(world.q_starts),
            seed=int(rng.integers(2**31 - 1)),
            duration=3.0,
        )
        record = run_episode(world, spec)
        untouched = untouched_mask(record)  # the "ideal" trajectory ends in the hole: its contacts excluded
        ep = record_spectrum(record, params)[untouched].max(axis=0)
        per_episode.append(ep.tolist())
        peak = np.maximum(peak, ep)
    return {
        "free_motion_band_amplitude": peak.tolist(),
        "free_motion_band_amplitude_max": float(peak.max()),
        "free_motion_band_amplitude_per_episode": per_episode,
        "band": [params.w_min, params.w_max],
        "window": params.N,
    }


def friction_spread(sensing: str, seed: int) -> dict[str, Any]:
    """Paper I Exp. 4 on joint 3 (``stiction_friction_dispersion``)."""
    from pandahrc.scenarios.runner import run_scenario

    m = run_scenario("stiction_friction_dispersion", seed=seed, progress=False, sensing=sensing)["metrics"]
    return {
        "friction_std_near_zero": m["near_zero_std"],
        "friction_std_elsewhere": m["elsewhere_std"],
        "friction_estimate_rms_error": m["estimate_rms_error"],
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    from pandahrc.experiments.sensing import estimate_error

    names = args.profiles or profile_names()
    unknown = [n for n in names if n not in profile_names()]
    if unknown:
        raise ValueError(f"unknown sensing profiles {unknown}; known: {profile_names()}")
    profiles: dict[str, Any] = {}
    for name in names:
        t0 = time.perf_counter()
        figures: dict[str, Any] = {}
        figures.update(free_motion_band(name, args.episodes, args.seed))
        if not args.no_friction:
            figures.update(friction_spread(name, args.seed))
        figures["estimate_error"] = estimate_error(name, args.seed)
        figures["sources"] = profile_sources(name)
        figures["wall_time"] = time.perf_counter() - t0
        profiles[name] = figures
        print(_line(name, figures), flush=True)
    return {
        "benchmark": "sensing",
        "seed": args.seed,
        "episodes": args.episodes,
        "paper": PAPER,
        "units": "N, Nm, s",
        "profiles": profiles,
    }


def _line(name: str, f: dict[str, Any]) -> str:
    band = ", ".join(f"{x:.3f}" for x in f["free_motion_band_amplitude"])
    fric = (
        ""
        if "friction_std_near_zero" not in f
        else f"; friction std near zero / elsewhere {f['friction_std_near_zero']:.3f} / "
        f"{f['friction_std_elsewhere']:.3f} Nm"
    )
    est = ", ".join(f"{k} {v['static']:.2f}/{v['push']:.2f}" for k, v in f["estimate_error"].items())
    peak = f["free_motion_band_amplitude_max"]
    return (
        f"{name}: free-motion band amplitude x/y/z {band} N (max {peak:.3f}){fric}; "
        f"estimate error static/push [N]: {est}"
    )


def handler(args: argparse.Namespace) -> int:
    try:
        summary = run(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    print(f"wrote {path}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser("sensing", help="calibration figures of the sensing profiles")
    p.add_argument("--profiles", nargs="+", default=None, help="profile names (default: all)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=positive_int, default=6, help="free-motion episodes per profile")
    p.add_argument("--no-friction", action="store_true", help="skip the 15 s Paper I Exp. 4 run")
    p.add_argument("--json", type=output_file, required=True, help="output JSON file")
    p.set_defaults(func=handler)
