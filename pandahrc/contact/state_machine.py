"""Contact detection state machine, Paper II Algorithm 1.

Per sample, with ``above_i = F_w^i > F_th`` (Eq. 4) for ``i in {X, Y, Z}``:

- FREE (L. 1-6): if any axis is above, the contact direction is the set of triggered axes, the
  contact time comes from the backward search along the dominant triggered axis (largest
  ``F_w``), and Algorithm 2 sets the state to COLL or COOP. A COLL result makes the triggered
  axes the active collision directions.
- COLL (L. 7-13): axes above the threshold that are not active collision directions are a new
  contact direction; it is classified (contact time along the new dominant axis). COOP ->
  cooperation while collided (state COOP); COLL -> the new axes join the active collision
  directions. Then (L. 13) active directions that stopped violating the threshold are removed.
  There is no COLL -> FREE transition in the paper (Sec. 5: not needed for peg-in-hole); a
  stopped collision direction that rises again is a new contact direction.
- COOP (L. 14-17): the cooperation has stopped only when all three axes are below ``F_th``
  (state FREE).

Every classification (including COLL -> COLL for a new collision direction) and every state
change yields a :class:`ContactEvent`.

``robust`` mode changes two things (``paper`` mode is Algorithm 1 as printed):

- hysteresis: a direction has "stopped violating" (L. 13, L. 15) only after ``F_w <= F_th`` for
  ``release_hold`` seconds in a row, so an amplitude hovering at the threshold does not drop and
  re-add a collision direction (each re-add is a new classification in the paper's rule);
- merging: a new direction in COLL whose backward-searched onset lies within ``merge_window`` of
  the last classified contact is the same contact seen on another axis (an impact crosses the
  threshold on x, y, z a few ms apart) and joins the active collision directions unclassified.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from pandahrc.contact.classifier import Classification, ContactClassifier, ContactLabel, ContactSnapshot
from pandahrc.contact.parameters import ContactParameters

AXES = ("x", "y", "z")


class ContactState(IntEnum):
    """Published as std_msgs/UInt8 by the node."""

    FREE = 0
    COLL = 1
    COOP = 2


class ContactEvent(NamedTuple):
    """One transition or classification of Algorithm 1."""

    previous: ContactState
    state: ContactState
    detection_time_ns: int  # t_det: the sample at which the transition happened [ns]
    contact_time_ns: int  # t_c from the backward search (= t_det for COOP -> FREE) [ns]
    directions: np.ndarray  # (3,) bool: the axes that triggered (new axes while COLL)
    spectrum: np.ndarray  # (3,) F_w at t_det [N]
    classification: Classification | None  # None for COOP -> FREE
    snapshot: ContactSnapshot | None

    @property
    def is_detection(self) -> bool:
        """A contact detection (FREE -> *, COLL -> *), as opposed to the end of a cooperation."""
        return self.classification is not None

    @property
    def delay(self) -> float:
        """``t_det - t_c`` [s]."""
        return (self.detection_time_ns - self.contact_time_ns) * 1e-9


SnapshotFn = Callable[[np.ndarray, int], ContactSnapshot]
"""``snapshot(triggered_axes, search_axis)``: the backward search and the classifier's inputs."""


class ContactStateMachine:
    """Algorithm 1; :meth:`step` once per sample with the band amplitudes."""

    def __init__(self, params: ContactParameters) -> None:
        self.params = params
        self.classifier = ContactClassifier(params)
        self.reset()

    def set_parameters(self, params: ContactParameters) -> None:
        self.params = params
        self.classifier.params = params

    def reset(self) -> None:
        """Back to FREE with no active collision directions."""
        self.state = ContactState.FREE
        self.active = np.zeros(3, dtype=bool)  # active collision directions
        self._below = np.zeros(3, dtype=np.int64)  # consecutive samples with F_w <= F_th, per axis
        self._last_onset_ns: int | None = None  # contact time of the last classification

    def step(self, time_ns: int, spectrum: np.ndarray, snapshot: SnapshotFn) -> ContactEvent | None:
        spectrum = np.asarray(spectrum, dtype=float)
        above = spectrum > self.params.F_th
        self._below = np.where(above, 0, self._below + 1)
        stopped = self._below >= self.params.hold_samples  # "stopped violating" (paper: below now)
        previous = self.state
        if self.state == ContactState.FREE:
            if above.any():
                return self._classify(time_ns, spectrum, above, snapshot, previous)
            return None
        if self.state == ContactState.COLL:
            new = above & ~self.active
            event = None
            if new.any():
                event = self._classify(time_ns, spectrum, new, snapshot, previous)
            if self.state == ContactState.COLL:
                self.active &= ~stopped  # L. 13: drop directions that stopped violating
            return event
        # COOP
        if stopped.all():
            self.state = ContactState.FREE
            return ContactEvent(previous, self.state, time_ns, time_ns, above, spectrum, None, None)
        return None

    def _classify(
        self,
        time_ns: int,
        spectrum: np.ndarray,
        axes: np.ndarray,
        snapshot: SnapshotFn,
        previous: ContactState,
    ) -> ContactEvent | None:
        search_axis = int(np.argmax(np.where(axes, spectrum, -np.inf)))
        snap = snapshot(axes, search_axis)
        merge = self.params.merge_ns
        if (
            previous == ContactState.COLL
            and merge is not None
            and self._last_onset_ns is not None
            and snap.contact_time_ns <= self._last_onset_ns + merge
        ):
            self.active = self.active | axes  # the same contact on another axis (robust mode)
            return None
        result = self.classifier.classify(snap)
        self._last_onset_ns = snap.contact_time_ns
        if result.label == ContactLabel.COLLISION:
            self.state = ContactState.COLL
            self.active = self.active | axes
        else:
            self.state = ContactState.COOP
            self.active = np.zeros(3, dtype=bool)
        return ContactEvent(previous, self.state, time_ns, snap.contact_time_ns, axes.copy(), spectrum.copy(),
                            result, snap)
