"""Paper II's peg-in-hole scenarios (``kind: contact_peg_collision`` etc.): one episode each.

Each runs one episode (:func:`pandahrc.experiments.contact.episode.run_episode`) through the real
nodes (``--via nodes``, the default) or the same stages on the direct closed loop (``--via
direct``): the impedance controller following the reference, the contact classifier reading the
robot's embedded sensors, the scripted person. The classifier's events in the loop are scored
against the simulator's ground truth; for the scenario's main event the metrics are
``detected`` (bool), ``detection_delay`` [s] (None if missed), ``label`` (the classifier's, None
if missed), ``truth`` (collision | cooperation), plus the per-step classifier cost (wall clock,
``step_time_*``) and every transition. YAML blocks: ``episode`` (kind, trajectory, start,
duration, and for cooperations ``operator: {profile, body, purpose, profiles_file}``),
``params`` (:class:`ContactParameters`), ``impedance``, ``plant``, ``task``, ``scene``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.state_machine import AXES, ContactEvent
from pandahrc.experiments.contact.episode import EpisodeRecord, EpisodeSpec, EpisodeWorld, run_episode
from pandahrc.experiments.contact.evaluation import LABELS, score_episode
from pandahrc.experiments.contact.peg_in_hole import PegInHoleTask
from pandahrc.operator.profile import load_profiles
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.scenarios.loader import ScenarioError


def _event_dict(e: ContactEvent) -> dict[str, Any]:
    out: dict[str, Any] = {
        "from": e.previous.name,
        "to": e.state.name,
        "detection_time": e.detection_time_ns * 1e-9,
        "contact_time": e.contact_time_ns * 1e-9,
        "directions": [a for a, on in zip(AXES, e.directions, strict=True) if on],
    }
    if e.classification is not None:
        c = e.classification
        out.update(
            label=LABELS[c.label],
            a1=c.a1,
            quotient_norm=c.quotient_norm,
            cos_opposition=c.cos_opposition,
            lever_arm=c.lever_arm,
            stop_rate=c.stop_rate,
            reason=c.reason,
        )
    return out


def _run(ctx: ScenarioContext, main: str) -> ScenarioOutcome:
    ep = dict(ctx.get("episode", {}) or {})
    op = dict(ep.pop("operator", {}) or {})
    params = ContactParameters.from_mapping(ctx.get("params"))
    world = EpisodeWorld(
        PegInHoleTask.from_mapping(ctx.get("task")),
        ctx.get("plant"),
        ctx.get("scene"),
        ctx.get("impedance"),
        params,
    )
    profiles = load_profiles(op.get("profiles_file")) if op else None
    spec = EpisodeSpec(
        kind=str(ep.get("kind", "collision")),
        trajectory=str(ep.get("trajectory", "top")),
        start=int(ep.get("start", 0)),
        seed=int(ctx.seed),
        profile=op.get("profile"),
        body=op.get("body"),
        purpose=op.get("purpose"),
        duration=float(ep.get("duration", 3.2)),
    )
    try:
        record: EpisodeRecord = run_episode(
            world, spec, profiles, via=ctx.via, transport=ctx.transport, bag=ctx.record
        )
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    events = record.events
    times = record.step_times if record.step_times is not None and record.step_times.size else [0.0]
    score = score_episode(0, record, events, tail=params.N * params.h)
    scored = {e.truth.label: e for e in reversed(score.events)}  # first of each class wins
    metrics: dict[str, Any] = {}
    for name, e in scored.items():
        if name == "collision_during_cooperation":
            continue
        block = {
            "detected": e.detected,
            "detection_delay": e.delay,
            "label": e.label,
            "truth": name,
            "onset": e.truth.time,
        }
        if name == main:
            metrics.update(block)
        else:
            metrics[name] = block
    if main not in scored:
        metrics.update(
            detected=False,
            detection_delay=None,
            label=None,
            truth=main,
            onset=None,
            note=f"no {main} happened in this episode",
        )
    metrics.update(
        false_detections=len(score.false_detections),
        events=[_event_dict(e) for e in events],
        step_time_median=float(np.median(times)),
        step_time_max=float(np.max(times)),
        reflex=record.reflex,
        episode=record.info,
        parameters=params.as_dict(),
    )
    return ScenarioOutcome(metrics=metrics, sim_duration=len(record.time_ns) * params.h, digest=record.digest)


def peg_collision(ctx: ScenarioContext) -> ScenarioOutcome:
    """A flawed reference runs the peg into the box; the main event is the collision."""
    return _run(ctx, "collision")


def peg_cooperation(ctx: ScenarioContext) -> ScenarioOutcome:
    """An operator pushes/pulls the robot in free motion; the main event is the cooperation."""
    return _run(ctx, "cooperation")


def coop_during_collision(ctx: ScenarioContext) -> ScenarioOutcome:
    """The peg is stuck on the box; an operator then helps (COLL -> COOP); main event: the cooperation."""
    return _run(ctx, "cooperation")


for _scenario in (peg_collision, peg_cooperation, coop_during_collision):
    _scenario.runs_via = True  # type: ignore[attr-defined]  # --via nodes (default) or direct
