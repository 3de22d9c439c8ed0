"""The contact detector and classifier, one :meth:`ContactDetector.step` per 1 ms sample.

Inputs are embedded-sensor estimates only (Paper II Sec. 3.1): the estimated external force at
the EE, ON the robot, base frame (``RobotState.wrench_ext_hat[:3]``, or the franka topic with
:func:`pandahrc.ros.conventions.libfranka_sign` applied; Eq. 9), the EE velocity from the joint
encoders, ``(J(q) dq)_{1:3}`` (Eq. 8 differentiated), and optionally the estimated moment about
the TCP (``wrench_ext_hat[3:]``, used by the robust mode's tool test). Never ground truth.

Per sample: band amplitude ``F_w`` (Eq. 4, :mod:`pandahrc.contact.spectrum`), history push,
Algorithm 1 (:mod:`pandahrc.contact.state_machine`) which calls the backward search
(:mod:`pandahrc.contact.onset`) and Algorithm 2 (:mod:`pandahrc.contact.classifier`) on a
detection.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pandahrc.contact.classifier import ContactSnapshot
from pandahrc.contact.evidence import history_capacity, take_snapshot
from pandahrc.contact.history import SignalHistory
from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.spectrum import NaiveSpectrum, SlidingDFT
from pandahrc.contact.state_machine import ContactEvent, ContactState, ContactStateMachine


class DetectorOutput(NamedTuple):
    """One sample's result."""

    state: ContactState  # after this sample
    spectrum: np.ndarray  # (3,) F_w^i = max band amplitude of the force along x, y, z [N]
    event: ContactEvent | None  # a transition/classification at this sample, else None


class ContactDetector:
    """Sliding-DFT detection + Algorithm 1/2. ``naive=True`` uses the full-FFT spectrum instead."""

    def __init__(self, params: ContactParameters | None = None, naive: bool = False) -> None:
        self.naive = naive
        self.params = (params or ContactParameters()).checked()
        self.machine = ContactStateMachine(self.params)
        self._build()

    def _build(self) -> None:
        p = self.params
        self.spectrum = NaiveSpectrum.from_parameters(p) if self.naive else SlidingDFT.from_parameters(p)
        self.history = SignalHistory(history_capacity(p))

    @property
    def state(self) -> ContactState:
        return self.machine.state

    def reset(self) -> None:
        """FREE, empty window and history."""
        self.machine.reset()
        self.spectrum.reset()
        self.history.reset()

    def set_parameters(self, params: ContactParameters) -> None:
        """Validated live change; a new ``N`` or band restarts the window (state is kept)."""
        params = params.checked()
        rebuild = (params.N, params.bins, params.h) != (self.params.N, self.params.bins, self.params.h)
        self.params = params
        self.machine.set_parameters(params)
        if rebuild:
            self._build()

    def step(
        self, time_ns: int, force: np.ndarray, velocity: np.ndarray, moment: np.ndarray | None = None
    ) -> DetectorOutput:
        """One sample: force ON the robot (3) [N], EE velocity (3) [m/s], moment about the TCP (3) [Nm]."""
        force = np.asarray(force, dtype=float)[:3]
        velocity = np.asarray(velocity, dtype=float)[:3]
        spectrum = self.spectrum.update(force)
        return self.step_spectrum(time_ns, spectrum, force, velocity, moment)

    def step_spectrum(
        self,
        time_ns: int,
        spectrum: np.ndarray,
        force: np.ndarray,
        velocity: np.ndarray,
        moment: np.ndarray | None = None,
    ) -> DetectorOutput:
        """As :meth:`step` with ``F_w`` computed elsewhere (replaying recorded spectra when tuning)."""
        self.history.push(time_ns, force, velocity, moment)
        event = self.machine.step(time_ns, spectrum, self._snapshot, self.history)
        return DetectorOutput(self.machine.state, spectrum, event)

    def _snapshot(self, axes: np.ndarray, search_axis: int) -> ContactSnapshot:
        return take_snapshot(self.params, self.history, axes, search_axis)
