"""Sliding DFT == FFT bins, the backward search, and the whole detector on constructed and simulated data."""

import numpy as np
import pytest

from pandahrc.contact.classifier import ContactLabel
from pandahrc.contact.detector import ContactDetector
from pandahrc.contact.onset import find_onset, forward_rate
from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.spectrum import NaiveSpectrum, SlidingDFT
from pandahrc.contact.state_machine import ContactState
from pandahrc.experiments.contact.campaign import load_setup
from pandahrc.experiments.contact.episode import EpisodeSpec, run_episode
from pandahrc.experiments.contact.evaluation import replay
from pandahrc.experiments.contact.scenarios import coop_during_collision, peg_collision, peg_cooperation
from pandahrc.scenarios.context import ScenarioContext
from pandahrc.scenarios.loader import load_scenario


def _window_fft(x, n_seen, N):
    """FFT of the window the detector holds after ``n_seen`` samples (pre-filled with x[0])."""
    window = np.array([x[max(0, j)] for j in range(n_seen - N, n_seen)])
    return np.fft.fft(window, axis=0)


@pytest.mark.parametrize(("N", "bins"), [(500, range(5, 51)), (64, range(0, 33)), (101, [1, 7, 50])])
def test_sliding_dft_equals_fft_bins(N, bins):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(3 * N + 17, 3)).cumsum(axis=0)
    dft = SlidingDFT(N, bins, resync_every=N + 3)
    scale = np.where((np.asarray(bins) == 0) | (2 * np.asarray(bins) == N), 1.0, 2.0) / N
    for n in range(1, len(x) + 1):
        norms = dft.update(x[n - 1])
        if n in (1, 2, N - 1, N, N + 1, N + 3, 2 * N + 5, len(x)):
            ref = np.abs(_window_fft(x, n, N)[list(bins)]) * scale[:, None]
            np.testing.assert_allclose(dft.amplitudes(), ref, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(norms, ref.max(axis=0), rtol=1e-9, atol=1e-9)
            np.testing.assert_array_equal(dft.window(), np.array([x[max(0, j)] for j in range(n - N, n)]))


def test_naive_spectrum_matches_sliding():
    """Same amplitudes sample by sample; which is cheaper is ``pandahrc bench contact``'s
    ``step_time_median`` against ``step_time_median_naive``."""
    p = ContactParameters()
    rng = np.random.default_rng(2)
    x = rng.normal(size=(2000, 3))
    fast, slow = SlidingDFT.from_parameters(p), NaiveSpectrum.from_parameters(p)
    for row in x:
        np.testing.assert_allclose(fast.update(row), slow.update(row), rtol=1e-9, atol=1e-10)


def test_amplitude_scaling_and_prefill():
    p = ContactParameters()
    dft = SlidingDFT.from_parameters(p)
    t = np.arange(1500) * p.h
    for k in range(1500):
        # 3.0 N at bin 10 (20 Hz) on x, a constant 5 N offset on y from the start, nothing on z
        norms = dft.update(np.array([3.0 * np.sin(2 * np.pi * 20.0 * t[k]), 5.0, 0.0]))
    assert norms[0] == pytest.approx(3.0, rel=1e-9)
    assert norms[1] == pytest.approx(0.0, abs=1e-9)  # offset from time 0: no fake step
    assert norms[2] == 0.0
    # a 1 N step peaks at 2 / (N sin(pi k / N)) at the 10 Hz bin (k = 5)
    step = SlidingDFT.from_parameters(p)
    peak = max(step.update(np.array([0.0, 0.0, float(k >= 100)]))[2] for k in range(1200))
    assert peak == pytest.approx(2.0 / (500 * np.sin(np.pi * 5 / 500)), rel=1e-6)


def test_backward_search_finds_the_rise():
    rng = np.random.default_rng(3)
    y = 0.02 * rng.normal(size=300)
    y[200:] += np.linspace(0.0, 8.0, 100)  # rises from sample 200
    onset = find_onset(y, tolerance=0.1, flat=10)
    assert onset.sense == 1.0 and 185 <= onset.index <= 203
    # a slow pre-contact drift does not drag the onset back
    z = np.linspace(0.0, -0.3, 300)
    z[250:] -= 20.0 * (1 - np.exp(-np.arange(50) / 5.0))
    onset = find_onset(z, tolerance=0.1, flat=10)
    assert onset.sense == -1.0 and 240 <= onset.index <= 251
    # a decayed impulse: the peak is behind the detection instant, the rise before it
    w = np.zeros(300)
    w[100:] = 30.0 * np.exp(-np.arange(200) / 7.0)
    onset = find_onset(w, tolerance=0.1, flat=10)
    assert onset.peak_index == 100 and 90 <= onset.index <= 100


def test_forward_rate():
    force = np.outer(np.arange(30.0), [1.0, -2.0, 0.0])  # 1 N and -2 N per sample
    np.testing.assert_allclose(forward_rate(force, 5, 10, 1e-3), [1000.0, -2000.0, 0.0])
    np.testing.assert_allclose(forward_rate(force, 25, 10, 1e-3), [1000.0, -2000.0, 0.0])  # shortened
    np.testing.assert_allclose(forward_rate(force, 29, 10, 1e-3), [1000.0, -2000.0, 0.0])  # at the end


def _rise(t, t0, tau):
    return np.where(t >= t0, 1.0 - np.exp(-(t - t0) / tau), 0.0)


def test_detector_collision_then_cooperation_while_collided_then_free():
    """Constructed embedded-sensor streams through the whole detector (paper mode, F_th = 0.3 N)."""
    p = ContactParameters(F_th=0.3)
    h = p.h
    t = np.arange(int(5.0 / h)) * h
    force = np.zeros((t.size, 3))
    # descends (with the small lateral components a real J dq has), stopped by the obstacle at 1 s
    velocity = np.where(t[:, None] < 1.0, [0.002, -0.001, -0.1], 0.0)
    force[:, 2] = 12.0 * _rise(t, 1.0, 0.005)  # the obstacle pushes up
    release = np.clip((t - 3.5) / 0.6, 0.0, 1.0)
    force[:, 1] = 12.0 * _rise(t, 2.5, 0.01) * (0.5 + 0.5 * np.cos(np.pi * release))  # a person, along y
    det = ContactDetector(p)
    events = []
    for k in range(t.size):
        out = det.step(int(round(t[k] * 1e9)), force[k] + 0.01 * np.sin(7 * k), velocity[k])
        if out.event is not None:
            events.append(out.event)
    FREE, COLL, COOP = ContactState.FREE, ContactState.COLL, ContactState.COOP
    # collision; cooperation while collided; the steady push leaves the band after N h (COOP ends,
    # Alg. 1 L. 15); the release is a new (cooperation) contact; it ends too
    assert [(e.previous, e.state) for e in events] == [
        (FREE, COLL),
        (COLL, COOP),
        (COOP, FREE),
        (FREE, COOP),
        (COOP, FREE),
    ]
    coll, coop, end = events[0], events[1], events[2]
    assert coll.directions.tolist() == [False, False, True]
    assert abs(coll.contact_time_ns * 1e-9 - 1.0) <= 0.011 and 0.0 < coll.delay < 0.05
    assert coll.classification.label == ContactLabel.COLLISION
    assert coll.classification.quotient_norm == pytest.approx(1.0, abs=0.01)  # force opposes motion
    assert coop.directions.tolist() == [False, True, False]  # the new direction
    assert abs(coop.contact_time_ns * 1e-9 - 2.5) <= 0.011
    assert coop.classification.quotient_norm == np.inf  # the robot is at rest: not an obstacle
    assert 2.5 + 0.4 < end.detection_time_ns * 1e-9 < 2.5 + p.N * h + 0.05
    assert 3.5 < events[3].detection_time_ns * 1e-9 < 4.1


@pytest.fixture(scope="module")
def collision_episode():
    setup = load_setup()
    from pandahrc.experiments.contact.campaign import make_world

    world = make_world(setup)
    rec = run_episode(world, EpisodeSpec("collision", "top", 0, seed=5, duration=2.6))
    return rec


@pytest.fixture(scope="module")
def coop_collision_episode():
    from pandahrc.experiments.contact.campaign import make_world
    from pandahrc.operator.profile import load_profiles

    world = make_world(load_setup())
    spec = EpisodeSpec("coop_collision", "top", 0, seed=1, profile="operator_2", duration=3.4)
    return run_episode(world, spec, load_profiles(None))


@pytest.mark.parametrize("episode", ["collision_episode", "coop_collision_episode"])
def test_replay_equals_the_live_detector(episode, request):
    rec = request.getfixturevalue(episode)
    assert rec.truth and rec.truth[0].label == "collision"
    reasons = set()
    for mode in ("paper", "robust"):
        p = ContactParameters(F_th=0.1, mode=mode, cos_collision=0.7)
        det = ContactDetector(p)
        live = []
        for k in range(len(rec.time_ns)):
            out = det.step(int(rec.time_ns[k]), rec.force[k], rec.velocity[k], rec.moment[k])
            if out.event is not None:
                live.append(out.event)
        offline = replay(rec, p)
        assert len(live) == len(offline) > 0
        for a, b in zip(live, offline, strict=True):
            assert (a.previous, a.state, a.detection_time_ns, a.contact_time_ns) == (
                b.previous,
                b.state,
                b.detection_time_ns,
                b.contact_time_ns,
            )
            np.testing.assert_array_equal(a.directions, b.directions)
            if a.classification is not None:
                assert a.classification.reason == b.classification.reason
                np.testing.assert_equal(a.classification.stop_rate, b.classification.stop_rate)
                reasons.add(a.classification.reason)
    assert "angle+tool+stop" in reasons  # robust: the impact passed the stop test
    if episode == "coop_collision_episode":
        assert "moment" in reasons  # robust: the hand on link 7 re-armed the collided machine


def test_peg_collision_scenario_reports_its_metrics():
    spec = load_scenario("contact_peg_collision")
    spec["episode"]["duration"] = 2.6
    out = peg_collision(
        ScenarioContext(name="contact_peg_collision", spec=spec, seed=1, progress=False, via="direct")
    )
    m = out.metrics
    assert m["truth"] == "collision"
    assert m["detected"] is True and m["label"] == "collision"
    assert 0.0 <= m["detection_delay"] < 0.2
    assert m["false_detections"] == 0 and not m["reflex"]
    # one event: the rim impact, opposing the motion at the tool and stopping it (robust mode)
    assert [(e["from"], e["to"], e["label"], e["reason"]) for e in m["events"]] == [
        ("FREE", "COLL", "collision", "angle+tool+stop")
    ]
    assert out.sim_duration == pytest.approx(2.6, abs=2e-3)
    assert m["step_time_median"] > 0.0  # reported; its size is measured by ``pandahrc bench contact``


@pytest.mark.parametrize(
    ("name", "function"),
    [
        ("contact_peg_collision", peg_collision),
        ("contact_peg_cooperation", peg_cooperation),
        ("contact_coop_during_collision", coop_during_collision),
    ],
)
def test_shipped_scenarios_label_their_events(name, function):
    """As shipped (robust mode, seed 0): the main event detected and labelled as its truth."""
    spec = load_scenario(name)
    m = function(ScenarioContext(name=name, spec=spec, seed=0, progress=False, via="direct")).metrics
    assert m["detected"] is True and m["label"] == m["truth"], m["events"]
    assert m["false_detections"] == 0
    first = m["events"][0]
    if m["truth"] == "collision" or "collision" in m:  # the impact: passed the stop test
        assert (first["label"], first["reason"]) == ("collision", "angle+tool+stop")
    if "collision" in m:
        assert m["collision"]["label"] == "collision"
        assert [e["to"] for e in m["events"][:2]] == ["COLL", "COOP"]  # cooperation while collided


@pytest.mark.parametrize(
    "name", ["contact_peg_collision", "contact_peg_cooperation", "contact_coop_during_collision"]
)
def test_scenario_task_block_matches_its_box(name):
    """The trajectories' hole (task block) is the hole the scene's boxes leave."""
    from pandahrc.experiments.contact.peg_in_hole import PegInHoleTask

    spec = load_scenario(name)
    task = PegInHoleTask.from_mapping(spec["task"])
    boxes = [o for o in spec["scene"]["objects"] if o["type"] == "box"]

    def inside(p):
        return any(np.all(np.abs(np.asarray(p) - b["pos"]) <= np.asarray(b["size"]) + 1e-9) for b in boxes)

    tops = {round(b["pos"][2] + b["size"][2], 9) for b in boxes}
    assert max(tops) == pytest.approx(task.top)
    cx, cy = task.hole
    hx, hy = task.hole_half
    for z in (task.top - 1e-3, task.top - task.depth + 1e-3):
        assert not inside([cx, cy, z])
        assert not inside([cx + hx - 1e-3, cy + hy - 1e-3, z])
        for dx, dy in ((hx + 1e-3, 0.0), (-hx - 1e-3, 0.0), (0.0, hy + 1e-3), (0.0, -hy - 1e-3)):
            assert inside([cx + dx, cy + dy, z])
    assert inside([cx, cy, task.top - task.depth - 1e-3])  # the hole has a bottom
    assert spec["scene"]["floor"] is False
