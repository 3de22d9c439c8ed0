"""Contact detection and classification from embedded sensors only (Paper II), no rclpy.

Inputs, per 1 ms sample: the estimated external force at the EE ON the robot, base frame
(``RobotState.wrench_ext_hat[:3]``, or the franka topic with ``libfranka_sign`` applied) and the
EE linear velocity from the encoders ``(J(q) dq)[:3]``. Never ground truth.

- :mod:`~pandahrc.contact.parameters`: ``ContactParameters`` (N, w_min, w_max, F_th, gamma...), ``validate()``
- :mod:`~pandahrc.contact.spectrum`: sliding DFT over the band's bins (O(bins)/step), naive full FFT (Eq. 4)
- :mod:`~pandahrc.contact.onset`: contact time by backward search along the contact axis
- :mod:`~pandahrc.contact.history`, :mod:`~pandahrc.contact.evidence`: the recent signals (live ring
  buffer or a recorded episode) and what is read from them (snapshot at t_c, robust stop/re-arm tests)
- :mod:`~pandahrc.contact.classifier`: Algorithm 2 (A1 sign test Eq. 5, Hadamard quotient Eq. 6), robust mode
- :mod:`~pandahrc.contact.state_machine`: Algorithm 1, FREE / COLL / COOP and its events
- :mod:`~pandahrc.contact.detector`: ``ContactDetector.step(time_ns, force, velocity)``, all of the above

The simulated Paper II experiment (task, episodes with simulated operators, scoring, tuning,
campaign) is :mod:`pandahrc.experiments.contact`; the node is
:mod:`pandahrc.nodes.contact_classifier` over :mod:`pandahrc.stages.contact_classifier`.

Use::

    det = ContactDetector(ContactParameters(F_th=0.85, gamma=6.2))
    out = det.step(state.time_ns, state.wrench_ext_hat[:3], (J @ state.dq)[:3])
    out.state, out.spectrum, out.event   # ContactState, F_w (3) [N], ContactEvent | None
"""

from pandahrc.contact.classifier import Classification, ContactClassifier, ContactLabel, ContactSnapshot
from pandahrc.contact.detector import ContactDetector, DetectorOutput
from pandahrc.contact.parameters import MODES, ContactParameters
from pandahrc.contact.spectrum import NaiveSpectrum, SlidingDFT
from pandahrc.contact.state_machine import AXES, ContactEvent, ContactState, ContactStateMachine

__all__ = [
    "AXES",
    "MODES",
    "Classification",
    "ContactClassifier",
    "ContactDetector",
    "ContactEvent",
    "ContactLabel",
    "ContactParameters",
    "ContactSnapshot",
    "ContactState",
    "ContactStateMachine",
    "DetectorOutput",
    "NaiveSpectrum",
    "SlidingDFT",
]
