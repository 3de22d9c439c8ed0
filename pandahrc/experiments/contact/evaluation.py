"""Scoring the classifier against the simulator's ground truth (Paper II Sec. 4, Tables 1-2).

Truth events (:func:`pandahrc.experiments.contact.episode.truth_events`): a collision starts when the robot
touches the environment after more than 0.5 s without contact (re-contacts within 0.5 s, i.e.
bounces and slides, belong to the same collision); a cooperation starts at the operator's grip
onset. Collisions whose contact force never exceeds ``min_force`` within their first 0.3 s are
grazes: neither scored nor counted as false detections.

Each detection (a classification of Algorithm 1) at ``t_d`` belongs to the truth event with the
latest onset among those with ``onset - 5 ms <= t_d <= end + tail`` (``tail`` = the window
length N h, how long the spectrum remembers an event). The first detection of an event gives
its detection delay ``t_d - onset`` and its label; later ones are counted as repeats. A detection
that belongs to no event is a false detection in free motion. An event with no detection is
missed; misses count as wrong in accuracy, specificity and sensitivity (the paper had none).
Collisions that start during a cooperation (or within 0.5 s after it) are outside Algorithm 1
(no COOP -> COLL transition) and are reported apart (``collisions_during_cooperation``).

- specificity = collisions labelled collision / collision events (the paper's "negative" class);
- sensitivity = cooperations labelled cooperation / cooperation events;
- accuracy = correctly labelled events / all events.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pandahrc.contact.classifier import ContactLabel, ContactSnapshot
from pandahrc.contact.evidence import history_capacity, take_snapshot
from pandahrc.contact.history import RecordedSignals
from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.spectrum import SlidingDFT
from pandahrc.contact.state_machine import ContactEvent, ContactState, ContactStateMachine
from pandahrc.experiments.contact.episode import EpisodeRecord, TruthEvent

LABELS = {ContactLabel.COLLISION: "collision", ContactLabel.COOPERATION: "cooperation"}
CLASSES = ("collision", "cooperation")


def record_spectrum(record: EpisodeRecord, params: ContactParameters) -> np.ndarray:
    """``F_w`` (T, 3) of a recorded episode with the sliding DFT (what the detector computes live)."""
    dft = SlidingDFT.from_parameters(params)
    return np.array([dft.update(f) for f in record.force]) if len(record.force) else np.zeros((0, 3))


def replay(
    record: EpisodeRecord, params: ContactParameters, spectrum: np.ndarray | None = None
) -> list[ContactEvent]:
    """Algorithm 1/2 over a recorded episode; same events as :class:`ContactDetector` fed live.

    Samples in FREE with no axis above ``F_th`` are skipped (Algorithm 1 does nothing there);
    the backward search reads the recorded arrays exactly as the detector's history holds them.
    """
    params = params.checked()
    F_w = record_spectrum(record, params) if spectrum is None else spectrum
    machine = ContactStateMachine(params)
    above_any = np.asarray((F_w > params.F_th).any(axis=1))
    signals = RecordedSignals(
        record.time_ns, record.force, record.velocity, record.moment, history_capacity(params)
    )
    times = record.time_ns
    events: list[ContactEvent] = []

    def snapshot(axes: np.ndarray, axis: int) -> ContactSnapshot:
        return take_snapshot(params, signals, axes, axis)

    for k in range(len(times)):
        if machine.state == ContactState.FREE and not above_any[k] and not machine.pending:
            continue
        signals.index = k
        event = machine.step(int(times[k]), F_w[k], snapshot, signals)
        if event is not None:
            events.append(event)
    return events


@dataclass
class ScoredEvent:
    truth: TruthEvent
    end: float  # [s]
    detected: bool = False
    delay: float | None = None  # t_d - onset [s]
    label: str | None = None
    repeats: list[str] = field(default_factory=list)

    @property
    def correct(self) -> bool:
        return self.detected and self.label == self.truth.label


@dataclass
class EpisodeScore:
    index: int
    profile: str | None
    events: list[ScoredEvent]
    false_detections: list[tuple[float, str]]  # (t_d [s], label) in free motion
    grazes: int

    def as_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "profile": self.profile,
            "events": [
                {
                    "truth": e.truth.label,
                    "onset": e.truth.time,
                    "detected": e.detected,
                    "delay": e.delay,
                    "label": e.label,
                    "repeats": e.repeats,
                    "peak_force": e.truth.peak_force,
                }
                for e in self.events
            ],
            "false_detections": self.false_detections,
        }


def _event_ends(record: EpisodeRecord, merge_gap: int = 500) -> list[float]:
    """Each truth event's end: release end (cooperation), last contact of its merged group (collision)."""
    t = record.time
    ends = []
    for ev in record.truth:
        if ev.label == "cooperation":
            active = np.flatnonzero(record.grip > 0.0)
            ends.append(float(t[active[-1]]) if active.size else ev.time)
            continue
        k = int(np.searchsorted(t, ev.time - 1e-9))
        on = np.flatnonzero(record.contact[k:]) + k
        if on.size == 0:
            ends.append(ev.time)
            continue
        gaps = np.flatnonzero(np.diff(on) > merge_gap)
        ends.append(float(t[on[gaps[0]] if gaps.size else on[-1]]))
    return ends


#: How long after a truth event's end a detection still belongs to it [s] (the window N h).
TAIL = 0.5
#: How early before a truth event's onset a detection already belongs to it [s].
LEAD = 0.005


def untouched_mask(record: EpisodeRecord) -> np.ndarray:
    """(T,) bool: free motion before the episode's first contact (before its first truth onset - LEAD).

    The robot's own-motion noise floor of ``F_w``: nothing has touched it yet. Later free-motion
    stretches (after an event's end + tail) still hold the contact's after-effects (a bounce's
    rebound, the spring-back after a release), which Algorithm 1 meets in COLL or COOP.
    """
    t = record.time
    first = min((ev.time for ev in record.truth), default=np.inf)
    return t < first - LEAD


def score_episode(
    index: int,
    record: EpisodeRecord,
    events: Iterable[ContactEvent],
    min_force: float = 1.0,
    tail: float = TAIL,
) -> EpisodeScore:
    """Attribute detections to truth events (module doc)."""
    ends = _event_ends(record)
    scored = [ScoredEvent(ev, end) for ev, end in zip(record.truth, ends, strict=True)]
    grazes = sum(1 for s in scored if s.truth.label != "cooperation" and s.truth.peak_force < min_force)
    false: list[tuple[float, str]] = []
    for e in events:
        if not e.is_detection:
            continue
        assert e.classification is not None
        t_d = e.detection_time_ns * 1e-9
        label = LABELS[e.classification.label]
        owners = [s for s in scored if s.truth.time - LEAD <= t_d <= s.end + tail]
        if not owners:
            false.append((t_d, label))
            continue
        owner = max(owners, key=lambda s: s.truth.time)
        if owner.truth.label != "cooperation" and owner.truth.peak_force < min_force:
            continue
        if owner.detected:
            owner.repeats.append(label)
        else:
            owner.detected, owner.delay, owner.label = True, t_d - owner.truth.time, label
    kept = [s for s in scored if not (s.truth.label != "cooperation" and s.truth.peak_force < min_force)]
    return EpisodeScore(index, record.spec.profile, kept, false, grazes)


def _fraction(num: int, den: int) -> float | None:
    return None if den == 0 else num / den


def summarize(scores: Sequence[EpisodeScore]) -> dict[str, Any]:
    """The campaign metrics (fractions, seconds); see the module doc for the definitions."""
    matrix = {c: {"collision": 0, "cooperation": 0, "missed": 0} for c in CLASSES}
    delays: dict[str, list[float]] = {c: [] for c in CLASSES}
    repeats = {c: {"collision": 0, "cooperation": 0} for c in CLASSES}
    per_profile: dict[str, list[int]] = {}
    during = {"events": 0, "detected": 0, "collision": 0, "cooperation": 0}
    false = 0
    for sc in scores:
        false += len(sc.false_detections)
        for e in sc.events:
            truth = e.truth.label
            if truth == "collision_during_cooperation":
                during["events"] += 1
                if e.detected:
                    during["detected"] += 1
                    during[e.label or "collision"] += 1
                continue
            if e.detected:
                matrix[truth][e.label or "missed"] += 1
                delays[truth].append(float(e.delay or 0.0))
            else:
                matrix[truth]["missed"] += 1
            for r in e.repeats:
                repeats[truth][r] += 1
            if truth == "cooperation":
                stats = per_profile.setdefault(str(sc.profile), [0, 0])
                stats[0] += int(e.correct)
                stats[1] += 1
    n_coll = sum(matrix["collision"].values())
    n_coop = sum(matrix["cooperation"].values())
    ok_coll = matrix["collision"]["collision"]
    ok_coop = matrix["cooperation"]["cooperation"]
    return {
        "events": {"collision": n_coll, "cooperation": n_coop},
        "confusion_matrix": matrix,
        "accuracy": _fraction(ok_coll + ok_coop, n_coll + n_coop),
        "specificity": _fraction(ok_coll, n_coll),
        "sensitivity": _fraction(ok_coop, n_coop),
        "detection_rate": _fraction(
            n_coll + n_coop - matrix["collision"]["missed"] - matrix["cooperation"]["missed"], n_coll + n_coop
        ),
        "false_detections": false,
        "detection_delay_mean": {c: (float(np.mean(d)) if d else None) for c, d in delays.items()},
        "detection_delay_std": {c: (float(np.std(d)) if d else None) for c, d in delays.items()},
        "per_profile_sensitivity": {p: _fraction(a, b) for p, (a, b) in sorted(per_profile.items())},
        "repeat_detections": repeats,
        "collisions_during_cooperation": during,
    }
