"""The Paper II evaluation campaign: plan, simulate, tune on a split, evaluate on the rest.

Plan (deterministic from the seed): a tuning split of episodes from one operator profile (the
first of the profile file unless named) giving nominally 28 collisions and 28 cooperations
(14 ``collision``, 14 ``coop_collision`` with one of each, 14 ``coop_free``), and evaluation
episodes cycling ``collision, coop_free, coop_collision`` (x3) and ``free``, operators
round-robin over all profiles, trajectories cycling (collisions: rim, top, top_slide, side;
cooperation during collision: top, side; free: ideal, approach), start poses and seeds drawn.
Smaller campaigns shrink the tuning split proportionally (at least one of each kind).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.contact.parameters import ContactParameters
from pandahrc.experiments.contact.episode import EpisodeRecord, EpisodeSpec, EpisodeWorld, run_episode
from pandahrc.experiments.contact.peg_in_hole import PegInHoleTask
from pandahrc.operator.profile import OperatorProfile
from pandahrc.plant.sensing.profile import resolve_name
from pandahrc.ros.yaml_values import load_yaml

DEFAULT_SETUP = Path(__file__).resolve().parents[3] / "config" / "scenarios" / "contact_peg_collision.yaml"
DURATION = {"collision": 3.2, "coop_free": 3.5, "coop_collision": 5.0, "free": 3.0}
_EVAL_PATTERN = ("collision", "coop_free", "coop_collision") * 3 + ("free",)
_TRAJ = {
    "collision": ("rim", "top", "top_slide", "side"),
    "coop_free": ("approach",),
    "coop_collision": ("top", "side"),
    "free": ("ideal", "approach"),
}


@dataclass(frozen=True)
class PlannedEpisode:
    spec: EpisodeSpec
    split: str  # "tuning" | "evaluation"


def load_setup(path: str | Path | None = None, sensing: str | None = None) -> dict[str, Any]:
    """The ``task``, ``scene``, ``plant``, ``impedance`` and ``params`` blocks of a scenario YAML, the
    plant's sensing profile ``sensing`` (else the scenario's ``sensing`` key, else ideal) in ``plant``."""
    file = Path(path) if path is not None else DEFAULT_SETUP
    data = load_yaml(file.read_text()) or {}
    missing = [k for k in ("task", "scene") if k not in data]
    if missing:
        raise ValueError(f"{file}: needs {missing} blocks")
    setup = {k: data.get(k) for k in ("task", "scene", "plant", "impedance", "params")}
    setup["plant"] = {**(setup["plant"] or {}), "sensing": resolve_name(sensing, data.get("sensing"))}
    return setup


def make_world(setup: Mapping[str, Any]) -> EpisodeWorld:
    """The campaign's world; the classifier in the loop runs the setup's ``params``."""
    return EpisodeWorld(
        PegInHoleTask.from_mapping(setup["task"]),
        setup.get("plant"),
        setup["scene"],
        setup.get("impedance"),
        ContactParameters.from_mapping(setup.get("params")),
    )


def plan_campaign(
    episodes: int,
    seed: int,
    profile_names: Sequence[str],
    tuning_profile: str | None = None,
    starts: int = 5,
) -> list[PlannedEpisode]:
    if episodes < 4:
        raise ValueError("a campaign needs at least 4 episodes")
    if not profile_names:
        raise ValueError("a campaign needs at least one operator profile")
    tuner = tuning_profile or profile_names[0]
    if tuner not in profile_names:
        raise ValueError(f"tuning profile {tuner!r} not among {list(profile_names)}")
    rng = np.random.default_rng(seed)
    per_kind = 14 if episodes >= 84 else max(1, episodes // 6)
    plan: list[PlannedEpisode] = []
    counters = {k: 0 for k in _TRAJ}

    def add(kind: str, profile: str | None, split: str) -> None:
        traj = _TRAJ[kind][counters[kind] % len(_TRAJ[kind])]
        counters[kind] += 1
        spec = EpisodeSpec(
            kind=kind,
            trajectory=traj,
            start=int(rng.integers(starts)),
            seed=int(rng.integers(2**31 - 1)),
            profile=profile if kind.startswith("coop") else None,
            duration=DURATION[kind],
        )
        plan.append(PlannedEpisode(spec, split))

    for _ in range(per_kind):
        add("collision", tuner, "tuning")
        add("coop_collision", tuner, "tuning")
        add("coop_free", tuner, "tuning")
    coop_index = 0
    for i in range(episodes - len(plan)):
        kind = _EVAL_PATTERN[i % len(_EVAL_PATTERN)]
        profile = None
        if kind.startswith("coop"):
            profile = profile_names[coop_index % len(profile_names)]
            coop_index += 1
        add(kind, profile, "evaluation")
    return plan


_WORKER: dict[str, Any] = {}


def _init_worker(setup: Mapping[str, Any], profiles: Mapping[str, OperatorProfile]) -> None:
    _WORKER["world"] = make_world(setup)
    _WORKER["profiles"] = profiles


def _simulate_one(spec: EpisodeSpec) -> EpisodeRecord:
    return run_episode(_WORKER["world"], spec, _WORKER["profiles"])


def simulate(
    setup: Mapping[str, Any],
    plan: Sequence[PlannedEpisode],
    profiles: Mapping[str, OperatorProfile],
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    via: str = "direct",
) -> tuple[list[EpisodeRecord], float]:
    """Run every planned episode (``jobs`` worker processes on the direct loop; the node chains of
    ``via="nodes"`` share one DDS domain, so they run one at a time); returns the records and
    the wall time [s]."""
    if via == "nodes" and jobs > 1:
        raise ValueError("--via nodes runs one episode at a time (one DDS domain): use --jobs 1")
    t0 = time.perf_counter()
    records: list[EpisodeRecord] = []
    if jobs <= 1:
        world = make_world(setup)
        for p in plan:
            records.append(run_episode(world, p.spec, profiles, via=via))
            if progress is not None:
                progress(1)
    else:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        with ctx.Pool(jobs, initializer=_init_worker, initargs=(dict(setup), dict(profiles))) as pool:
            for rec in pool.imap(_simulate_one, [p.spec for p in plan]):
                records.append(rec)
                if progress is not None:
                    progress(1)
    return records, time.perf_counter() - t0
