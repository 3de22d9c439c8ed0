"""Robust mode's additions on constructed signals: the stop test and the re-arm tests in COLL.

The spectra are scripted (axis above / below F_th as wanted), the force, moment and velocity are
constructed streams read through :class:`RecordedSignals`, the same path as the offline replay.
"""

import numpy as np
import pytest

from pandahrc.contact.classifier import ContactLabel
from pandahrc.contact.evidence import (
    history_capacity,
    off_tool_moment,
    stopping_rate,
    take_snapshot,
    window_energy,
)
from pandahrc.contact.history import RecordedSignals, SignalHistory
from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.state_machine import ContactState, ContactStateMachine

F, C, P = ContactState.FREE, ContactState.COLL, ContactState.COOP
ROBUST = ContactParameters(mode="robust", F_th=0.3, cos_collision=0.5, stop_rate=10.0)
MS = 1_000_000  # ns


class Stream:
    """T samples at 1 kHz: force, velocity, moment (zeros) and band amplitudes (all below F_th)."""

    def __init__(self, seconds: float = 3.0) -> None:
        n = int(round(seconds * 1000))
        self.time_ns = np.arange(n, dtype=np.int64) * MS
        self.t = self.time_ns * 1e-9
        self.force = np.zeros((n, 3))
        self.velocity = np.zeros((n, 3))
        self.moment = np.zeros((n, 3))
        self.spectrum = np.full((n, 3), 0.01)

    def run(self, params: ContactParameters = ROBUST, with_signals: bool = True):
        machine = ContactStateMachine(params)
        signals = RecordedSignals(
            self.time_ns, self.force, self.velocity, self.moment, history_capacity(params)
        )

        def snapshot(axes, axis):
            return take_snapshot(params, signals, axes, axis)

        events = []
        for k in range(len(self.time_ns)):
            signals.index = k
            source = signals if with_signals else None
            e = machine.step(int(self.time_ns[k]), self.spectrum[k], snapshot, source)
            if e is not None:
                events.append(e)
        return machine, events


def impact(s: Stream, at: float = 1.0, speed: float = 0.1, force: float = 10.0) -> None:
    """Descending at ``speed``, stopped by an obstacle within 3 ms at ``at`` (force up, z above F_th)."""
    s.velocity[:, 2] = np.where(s.t < at, -speed, -speed * np.clip(1.0 - (s.t - at) / 0.003, 0.0, 1.0))
    s.force[:, 2] = force * np.clip((s.t - at) / 0.005, 0.0, 1.0)
    s.spectrum[s.t >= at + 0.002, 2] = 1.0


# -- evidence ---------------------------------------------------------------------------------


def test_stopping_rate_tells_an_impact_from_a_braking_hand():
    p = ROBUST
    s = Stream(1.2)
    impact(s)
    sig = RecordedSignals(s.time_ns, s.force, s.velocity, None, history_capacity(p))
    sig.index = 1030
    rate, complete = stopping_rate(p, sig, 1000 * MS)
    assert complete and rate == pytest.approx(1.0 / 0.005, rel=0.05)  # stopped in 3 ms: ~0.1 / 5 ms / 0.1
    sig.index = 1001  # right after t_c: not yet decelerated, window incomplete
    rate, complete = stopping_rate(p, sig, 1000 * MS)
    assert not complete and rate < 10.0
    # a hand braking at 0.5 m/s^2 from 0.1 m/s: 5 1/s
    s.velocity[:, 2] = np.where(s.t < 1.0, -0.1, -0.1 + 0.5 * (s.t - 1.0))
    sig.index = 1030
    assert stopping_rate(p, sig, 1000 * MS)[0] == pytest.approx(5.0, rel=0.01)
    # the robot's own acceleration before the contact is not the contact's
    s.velocity[:, 2] = -0.1 - 1.0 * (s.t - 1.0)  # speeding up at 1 m/s^2 throughout
    assert stopping_rate(p, sig, 1000 * MS)[0] == pytest.approx(0.0, abs=1e-9)
    # at rest: undefined
    s.velocity[:] = 0.0
    assert np.isnan(stopping_rate(p, sig, 1000 * MS)[0])


def test_window_energy_and_off_tool_moment():
    p = ContactParameters(mode="robust", energy_window=0.1)
    hist = SignalHistory(history_capacity(p))
    for k in range(300):
        hist.push(k * MS, np.array([0.0, 0.0, 10.0]), np.array([0.0, 0.0, 0.05]))
    assert window_energy(p, hist) == pytest.approx(10.0 * 0.05 * 0.1)  # 100 samples of 0.5 W
    dF = np.array([0.0, 0.0, 10.0])
    at_tip = np.cross([0.02, 0.0, -0.015], dF)
    on_link = np.cross([0.0, 0.2, 0.3], dF)
    assert off_tool_moment(dF, at_tip, 0.05) < 0.0
    assert off_tool_moment(dF, on_link, 0.05) == pytest.approx(2.0 - 0.5)


def test_history_recent_is_time_ordered_across_the_wrap():
    hist = SignalHistory(5)
    for k in range(8):
        hist.push(k, np.full(3, k), np.full(3, -k))
    times, force, velocity, moment = hist.recent(4)
    assert times.tolist() == [4, 5, 6, 7] and force[:, 0].tolist() == [4, 5, 6, 7] and moment is None
    hist.push(8, np.zeros(3), np.zeros(3), np.ones(3))
    assert hist.recent(2)[3] is not None


# -- the stop test ------------------------------------------------------------------------------


def test_impact_is_a_collision_decided_as_soon_as_the_ee_stops():
    s = Stream(1.5)
    impact(s)
    machine, events = s.run()
    assert [(e.previous, e.state) for e in events] == [(F, C)]
    e = events[0]
    assert e.classification.reason == "angle+tool+stop" and e.classification.stop_rate >= 10.0
    assert e.detection_time_ns < (1000 + 20) * MS  # before the stop window ends
    assert machine.active.tolist() == [False, False, True]


def test_opposing_force_without_a_stop_is_a_cooperation_after_the_window():
    """An upward pull during a descent: against the motion (a collision to the angle test), no stop."""
    s = Stream(1.5)
    s.velocity[:, 2] = np.where(s.t < 1.0, -0.1, -0.1 + 0.5 * (s.t - 1.0))
    s.force[:, 2] = 2.0 * np.clip((s.t - 1.0) / 0.1, 0.0, 1.0)
    s.spectrum[s.t >= 1.01, 2] = 1.0
    machine, events = s.run()
    assert [(e.previous, e.state) for e in events] == [(F, P)]
    e = events[0]
    assert e.classification.reason == "no stop" and e.classification.label == ContactLabel.COOPERATION
    assert e.classification.cos_opposition > 0.9  # the angle test alone would have said collision
    assert e.classification.stop_rate == pytest.approx(5.0, rel=0.05)
    t_c = e.contact_time_ns
    assert e.detection_time_ns == t_c + ROBUST.samples(ROBUST.stop_window) * MS  # waited the window out
    # while waiting the state stayed FREE and no event came
    assert not machine.pending


def test_paper_mode_and_switched_off_stop_test_decide_at_once():
    s = Stream(1.5)
    s.velocity[:, 2] = np.where(s.t < 1.0, -0.1, -0.1 + 0.5 * (s.t - 1.0))
    s.force[:, 2] = 2.0 * np.clip((s.t - 1.0) / 0.1, 0.0, 1.0)
    s.spectrum[s.t >= 1.01, 2] = 1.0
    for params in (ROBUST.with_values(stop_rate=0.0), ContactParameters(F_th=0.3)):
        _, events = s.run(params)
        assert (events[0].previous, events[0].state) == (F, C)
        assert events[0].detection_time_ns == 1010 * MS
        assert np.isnan(events[0].classification.stop_rate)
        if params.mode == "paper":
            assert len(events) == 1  # and stays collided
        else:  # the pull reverses the robot at 1.2 s: the energy it gives then ends the collision
            assert [(e.previous, e.state) for e in events[1:]] == [(C, P)]
            assert events[1].classification.reason == "energy"
            assert 1.2 < events[1].detection_time_ns * 1e-9 < 1.4


# -- re-arm while collided ------------------------------------------------------------------------


def test_energy_given_by_a_lift_ends_the_collision():
    s = Stream(2.0)
    impact(s)
    lift = s.t >= 1.5
    s.velocity[lift, 2] = 0.05 * np.clip((s.t[lift] - 1.5) / 0.02, 0.0, 1.0)  # a person lifts the peg off
    s.force[lift, 2] = 10.0 + 5.0 * np.clip((s.t[lift] - 1.5) / 0.05, 0.0, 1.0)
    machine, events = s.run()
    assert [(e.previous, e.state) for e in events] == [(F, C), (C, P)]
    e = events[1]
    assert e.classification.reason == "energy" and e.classification.label == ContactLabel.COOPERATION
    assert 1.5 < e.detection_time_ns * 1e-9 < 1.6
    assert machine.active.tolist() == [False, False, False]
    # no re-arm tests: the collision stays (Algorithm 1 as printed has no way out on an active axis)
    _, events = s.run(ROBUST.with_values(energy_threshold=0.0, moment_threshold=0.0, rise_factor=0.0))
    assert [(e.previous, e.state) for e in events] == [(F, C)]


def test_off_tool_moment_ends_the_collision_even_at_rest():
    s = Stream(2.0)
    impact(s)
    s.moment[s.t >= 1.5] = np.cross([0.0, 0.3, 0.4], [0.0, 2.0, 0.0])  # a push on an upper link
    s.force[s.t >= 1.5, 1] = 2.0
    _, events = s.run()
    assert [(e.previous, e.state) for e in events] == [(F, C), (C, P)]
    assert events[1].classification.reason == "moment" and events[1].detection_time_ns == 1500 * MS
    # the same force change at the fingertip is the obstacle's: nothing
    s.moment[s.t >= 1.5] = np.cross([0.02, 0.0, -0.015], [0.0, 2.0, 0.0])
    _, events = s.run()
    assert [(e.previous, e.state) for e in events] == [(F, C)]


def test_re_arm_waits_for_the_collision_to_settle():
    s = Stream(2.0)
    impact(s)
    s.moment[s.t >= 1.1] = np.cross([0.0, 0.3, 0.4], [0.0, 2.0, 0.0])  # within rearm_settle of the impact
    s.force[s.t >= 1.1, 1] = 2.0
    _, events = s.run()
    assert [(e.previous, e.state) for e in events] == [(F, C)]  # the baseline already holds it


def test_band_rise_on_an_active_axis_is_a_new_contact_only_when_moving():
    s = Stream(2.5)
    impact(s)
    s.spectrum[(s.t >= 1.5) & (s.t < 1.6), 2] = 5.0  # a rise at rest: the standing collision's
    # the peg slips free, moves again and hits a second obstacle at 2.0 s
    moving = (s.t >= 1.8) & (s.t < 2.0)
    s.velocity[moving, 2] = -0.1
    s.velocity[s.t >= 2.0, 2] = -0.1 * np.clip(1.0 - (s.t[s.t >= 2.0] - 2.0) / 0.003, 0.0, 1.0)
    s.force[s.t >= 2.0, 2] = 10.0 + 10.0 * np.clip((s.t[s.t >= 2.0] - 2.0) / 0.005, 0.0, 1.0)
    s.spectrum[s.t >= 2.003, 2] = 5.0
    _, events = s.run()
    assert [(e.previous, e.state) for e in events] == [(F, C), (C, C)]
    e = events[1]
    assert e.classification.reason == "angle+tool+stop" and abs(e.contact_time_ns * 1e-9 - 2.0) < 0.005


def test_without_signals_the_robust_machine_is_algorithm_1_with_its_tests():
    """The scripted-snapshot use (no signals): no stop wait, no re-arm."""
    s = Stream(2.0)
    impact(s)
    s.moment[s.t >= 1.5] = np.cross([0.0, 0.3, 0.4], [0.0, 2.0, 0.0])
    _, events = s.run(with_signals=False)
    assert [(e.previous, e.state) for e in events] == [(F, C)]
    assert np.isnan(events[0].classification.stop_rate)


# -- tuning ------------------------------------------------------------------------------------------


def _record(kind: str):
    from pandahrc.experiments.contact.episode import EpisodeRecord, EpisodeSpec, TruthEvent

    s = Stream(2.0)
    n = len(s.t)
    contact, grip = np.zeros(n, dtype=bool), np.zeros(n)
    if kind == "collision":
        impact(s)
        contact[s.t >= 1.0] = True
        truth = [TruthEvent(1.0, "collision", 10.0, "box")]
    else:  # an upward pull during a descent: opposes the motion, brakes it at 0.5 m/s^2
        s.velocity[:, 2] = np.where(s.t < 1.0, -0.1, -0.1 + 0.5 * (s.t - 1.0))
        s.force[:, 2] = 2.0 * np.clip((s.t - 1.0) / 0.1, 0.0, 1.0)
        grip[s.t >= 1.0] = 1.0
        truth = [TruthEvent(1.0, "cooperation", 2.0, "panda_hand")]
    spec = EpisodeSpec(kind, "top", 0, seed=0, profile=None if kind == "collision" else "operator_1")
    return EpisodeRecord(
        spec,
        s.time_ns,
        s.force,
        s.velocity,
        contact,
        contact * 10.0,
        grip,
        grip * 2.0,
        truth=truth,
        moment=s.moment,
    )


def test_robust_tuning_picks_a_stop_rate_between_the_classes():
    from pandahrc.experiments.contact.evaluation import record_spectrum
    from pandahrc.experiments.contact.tuning import STOP_GRID, evaluate, tune

    records = [_record("collision"), _record("coop_free")]
    base = ContactParameters(mode="robust", cos_collision=0.5)
    spectra = [record_spectrum(r, base) for r in records]
    best, grid = tune(records, spectra, base, [0, 1])
    assert len(grid) == len(STOP_GRID) * len({row["F_th"] for row in grid})
    assert 5.0 < best.stop_rate <= 200.0  # the pull brakes at 5 1/s, the impact stops at ~200 1/s
    m = evaluate(records, spectra, best)
    assert (m["accuracy"], m["false_detections"]) == (1.0, 0)
    # the stop test is what separates them: without it the pull is a collision at any F_th
    m = evaluate(records, spectra, best.with_values(stop_rate=0.0))
    assert m["sensitivity"] == 0.0


def test_untouched_mask_is_free_motion_before_the_first_contact():
    from pandahrc.experiments.contact.evaluation import LEAD, untouched_mask

    rec = _record("coop_free")
    mask = untouched_mask(rec)
    t = rec.time
    assert mask[t < 1.0 - LEAD - 1e-9].all() and not mask[t >= 1.0 - LEAD - 1e-9].any()
    rec.truth = []
    assert untouched_mask(rec).all()


def test_detection_threshold_is_the_lowest_grid_value_over_the_noise_margin():
    from pandahrc.experiments.contact.tuning import F_TH_GRID, NOISE_MARGIN, detection_threshold

    assert NOISE_MARGIN == 2.0
    assert detection_threshold(0.0) == F_TH_GRID[0] == 0.04
    assert detection_threshold(0.02) == 0.04  # 2 x 0.02 = 0.04 is allowed (>=)
    assert detection_threshold(0.0201) == 0.06
    assert detection_threshold(0.03) == 0.06
    assert detection_threshold(0.0301) == 0.08
    assert detection_threshold(0.045) == 0.1
    assert detection_threshold(0.03, noise_margin=3.0) == 0.1
    assert detection_threshold(5.0) == F_TH_GRID[-1]  # nothing high enough: the largest value


def _released(kind: str):
    """A constructed episode whose contact ends at 1.2 s (free again after 1.2 + TAIL = 1.7 s)."""
    rec = _record(kind)
    rec.grip[rec.time > 1.2] = 0.0
    rec.contact[rec.time > 1.2] = False
    return rec


@pytest.mark.parametrize("mode", ["robust", "paper"])
def test_tuning_takes_f_th_from_the_free_motion_amplitude(mode):
    from pandahrc.experiments.contact.evaluation import record_spectrum
    from pandahrc.experiments.contact.tuning import evaluate, free_motion_amplitude, tune

    records = [_record("collision"), _record("coop_free")]
    base = ContactParameters(mode=mode, cos_collision=0.5)
    spectra = [record_spectrum(r, base) for r in records]
    # the constructed free motion is noise-free: the lowest grid value
    assert free_motion_amplitude(records, spectra, [0, 1]) < 0.01
    assert tune(records, spectra, base, [0, 1])[0].F_th == 0.04
    # known free-motion peaks before the first contact: 0.045 N (collision episode), 0.035 N (cooperation)
    spectra[0][np.isclose(records[0].time, 0.5), 1] = 0.045
    spectra[1][np.isclose(records[1].time, 0.7), 2] = 0.035
    assert free_motion_amplitude(records, spectra, [0, 1]) == pytest.approx(0.045)
    best, table = tune(records, spectra, base, [0, 1])
    assert best.F_th == 0.1  # lowest grid value >= 2 x 0.045
    assert {row["F_th"] for row in table} == {0.1}
    assert all(row["free_motion_F_w_max"] == pytest.approx(0.045) for row in table)
    # only the tuning indices count: the cooperation episode alone peaks at 0.035 N, 2 x 0.035 = 0.07
    assert tune(records, spectra, base, [1])[0].F_th == 0.08
    # what the margin guards against: at the grid value below 0.09 N the 0.045 N peak is a false detection
    assert evaluate(records, spectra, best.with_values(F_th=0.04), [0])["false_detections"] == 1
    assert evaluate(records, spectra, best, [0, 1])["false_detections"] == 0


def test_bench_reports_the_tuning_without_the_noise_margin_too():
    from pandahrc.bench.contact import _bare_criterion
    from pandahrc.experiments.contact.evaluation import record_spectrum
    from pandahrc.experiments.contact.tuning import tune

    records = [_record("collision"), _record("coop_free")]
    base = ContactParameters(mode="paper", cos_collision=0.5)
    spectra = [record_spectrum(r, base) for r in records]
    spectra[0][np.isclose(records[0].time, 0.5), 1] = 0.045  # free-motion peak before the contact
    assert tune(records, spectra, base, [0, 1])[0].F_th == 0.1  # 2 x 0.045
    bare = _bare_criterion(records, spectra, base, [0, 1], [0, 1])
    assert bare["noise_margin"] == 1.0
    assert bare["parameters"]["F_th"] == 0.06  # the lowest grid value above the peak: no false detection
    assert bare["false_detections"] == 0
    assert set(bare) >= {"accuracy", "specificity", "sensitivity", "detection_delay_mean"}


@pytest.mark.parametrize("mode", ["robust", "paper"])
def test_tuning_raises_f_th_until_the_tuning_split_has_no_false_detection(mode):
    from pandahrc.experiments.contact.evaluation import record_spectrum
    from pandahrc.experiments.contact.tuning import evaluate, free_motion_amplitude, tune

    records = [_released("collision"), _record("coop_free")]
    base = ContactParameters(mode=mode, cos_collision=0.5)
    spectra = [record_spectrum(r, base) for r in records]
    t = records[0].time
    spectra[0][t > 1.3] = 0.01  # the collision is over, the window is quiet again ...
    spectra[0][np.isclose(t, 1.9), 0] = 0.07  # ... but for an after-effect at 1.9 s, in free motion
    # not noise before a contact: the amplitude does not see it, step 1 gives the lowest grid value
    assert free_motion_amplitude(records, spectra, [0, 1]) < 0.01
    assert evaluate(records, spectra, base.with_values(F_th=0.06), [0])["false_detections"] == 1
    best, table = tune(records, spectra, base, [0, 1])
    assert best.F_th == 0.08  # 0.04 and 0.06 detect the 0.07 N after-effect: the next value
    assert [row["F_th"] for row in table][0] == 0.04 and {row["F_th"] for row in table} == {0.04, 0.06, 0.08}
    assert evaluate(records, spectra, best, [0, 1])["false_detections"] == 0
