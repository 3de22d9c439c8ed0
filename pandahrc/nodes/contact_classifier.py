"""``contact_classifier``: Paper II contact detection and classification from embedded sensors.

Subscribes only to what the robot's own sensors give:

- ``/franka_robot_state_broadcaster/external_wrench_in_base_frame`` (geometry_msgs/WrenchStamped,
  libfranka sign: robot on environment; the wrench ON the robot is ``libfranka_sign`` of it: the
  force for detection, the moment about the TCP for the robust mode's tool test);
- ``/joint_states`` (sensor_msgs/JointState: q, dq -> EE velocity ``(J(q) dq)[:3]``).

Nothing under ``/ground_truth``. Each stamp for which both have arrived is one step of
:class:`pandahrc.stages.contact_classifier.ContactClassifierStage` (the detector
:class:`pandahrc.contact.ContactDetector`); with the hardware node at 1 kHz that is 1 kHz.

Publishes (standard messages):

- ``~/state`` (std_msgs/UInt8) every step: 0 FREE, 1 COLL (collision), 2 COOP (cooperation);
- ``~/spectrum`` (std_msgs/Float64MultiArray, layout label ``F_w_x,F_w_y,F_w_z``) every step:
  the band's L-inf DFT amplitude per axis [N] (Eq. 4);
- ``~/event`` (diagnostic_msgs/DiagnosticStatus) on every transition/classification:
  ``name`` = ``contact_classifier``, ``message`` = ``FROM->TO``, ``level`` WARN for a collision,
  OK otherwise, and ``values`` (KeyValue, numbers as text, SI): ``from``, ``to``, ``label``
  (collision | cooperation | none), ``directions`` (e.g. ``x,z``), ``detection_time`` and
  ``contact_time`` [s, sim time from the stamps], ``delay`` [s], ``spectrum_x/y/z`` [N],
  ``a1`` (Eq. 5 true on a triggered axis), ``quotient_norm`` (Eq. 6), ``gamma``,
  ``cos_opposition``, ``lever_arm`` [m] and ``stop_rate`` [1/s] (robust mode tests), ``reason``
  (the test that decided the label: ``a1``, ``eq6``, ``not eq6`` in paper mode; ``angle+tool+stop``,
  ``rest``, ``angle``, ``lever``, ``no stop``, ``energy``, ``moment`` in robust mode),
  ``force_rate_x/y/z`` [N/s], ``force_change_x/y/z`` [N],
  ``velocity_x/y/z`` [m/s] (at the contact time), ``mode``.

Service ``~/reset`` (std_srvs/Trigger): back to FREE with an empty window. Parameters (all live
reconfigurable; a value set that :meth:`ContactParameters.validate` rejects is refused with its
reasons, e.g. ``w_max`` above Nyquist or ``w_min`` below ``1/(N h)``): see :data:`PARAMETERS`.
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_srvs.srv import Trigger

from pandahrc.contact.detector import ContactDetector
from pandahrc.contact.parameters import MODES, ContactParameters
from pandahrc.contact.state_machine import ContactEvent
from pandahrc.nodes.step_times import StepTimes
from pandahrc.ros import topics
from pandahrc.ros.codecs import (
    Float64MultiArrayCodec,
    JointStateCodec,
    JointStateSample,
    UInt8Codec,
    WrenchSample,
    WrenchStampedCodec,
)
from pandahrc.ros.conventions import BASE_FRAME, MessageRejected, joint_vector, wrench_vector
from pandahrc.ros.parameters import ParameterSpec, declare_parameters, finite_in, integer_in, one_of
from pandahrc.ros.transport import STATE_QOS, TRANSPORT_PARAMETER, Outlet, PolledInputs, subscribe
from pandahrc.stages.contact_classifier import (
    ClassifierInput,
    ContactClassifierStage,
    event_message,
    event_values,
)

_D = ContactParameters()


# the sliding DFT holds a (bins, N) table and an (N, 3) window: N is a size that allocates
_WINDOW = integer_in(2, 2000, "the sliding DFT allocates N x band bins")

PARAMETERS = (
    ParameterSpec("N", _D.N, "sliding-window length [samples] (Paper II: 500)", _WINDOW),
    ParameterSpec("w_min", _D.w_min, "lowest band frequency [Hz], >= 1/(N h)", finite_in(0.0, 1e6)),
    ParameterSpec("w_max", _D.w_max, "highest band frequency [Hz], <= 1/(2h)", finite_in(0.0, 1e6)),
    ParameterSpec(
        "F_th", _D.F_th, "detection threshold on the band amplitude [N] (Eq. 4)", finite_in(1e-9, 1e4)
    ),
    ParameterSpec("gamma", _D.gamma, "Hadamard-quotient threshold (Eq. 6)", finite_in(1e-9, 1e6)),
    ParameterSpec("mode", _D.mode, "classification: paper (Algorithm 2) or robust", one_of(*MODES)),
    ParameterSpec("sample_period", _D.h, "h [s] (the robot's 1 ms)", finite_in(1e-5, 1.0)),
    ParameterSpec("onset_lookback", _D.onset_lookback, "backward search span [s]", finite_in(1e-5, 10.0)),
    ParameterSpec(
        "onset_tolerance", _D.onset_tolerance, "backward search noise tolerance [N]", finite_in(0.0, 100.0)
    ),
    ParameterSpec(
        "derivative_window", _D.derivative_window, "dF/dt forward difference [s]", finite_in(1e-5, 1.0)
    ),
    ParameterSpec(
        "velocity_floor", _D.velocity_floor, "EE speed counted as at rest [m/s]", finite_in(0.0, 1.0)
    ),
    ParameterSpec(
        "cos_collision",
        _D.cos_collision,
        "robust mode: collision iff -u_dF . u_v >= this",
        finite_in(-1.0, 1.0),
    ),
    ParameterSpec(
        "release_hold",
        _D.release_hold,
        "robust mode: below F_th this long = stopped [s]",
        finite_in(0.0, 10.0),
    ),
    ParameterSpec(
        "merge_window",
        _D.merge_window,
        "robust mode: onsets this close = same contact [s]",
        finite_in(0.0, 10.0),
    ),
    ParameterSpec(
        "tool_radius",
        _D.tool_radius,
        "robust mode: obstacle contacts lie this close to the TCP",
        finite_in(1e-6, 2.0),
    ),
    ParameterSpec(
        "moment_noise",
        _D.moment_noise,
        "robust mode: moment excess the tool test ignores [Nm]",
        finite_in(0.0, 100.0),
    ),
    ParameterSpec(
        "stop_window",
        _D.stop_window,
        "robust mode: a collision stops the EE within this [s]",
        finite_in(1e-5, 1.0),
    ),
    ParameterSpec(
        "stop_rate",
        _D.stop_rate,
        "robust mode: ... at deceleration/speed >= this [1/s]; 0 = off",
        finite_in(0.0, 1e4),
    ),
    ParameterSpec(
        "stop_difference",
        _D.stop_difference,
        "robust mode: velocity difference for the deceleration [s]",
        finite_in(1e-5, 1.0),
    ),
    ParameterSpec(
        "rearm_settle",
        _D.rearm_settle,
        "robust mode: re-arm tests start this long after a collision [s]",
        finite_in(0.0, 10.0),
    ),
    ParameterSpec(
        "energy_window", _D.energy_window, "robust mode: external energy window [s]", finite_in(1e-5, 10.0)
    ),
    ParameterSpec(
        "energy_threshold",
        _D.energy_threshold,
        "robust mode: re-arm on external energy above this [J]; 0 = off",
        finite_in(0.0, 1e3),
    ),
    ParameterSpec(
        "moment_threshold",
        _D.moment_threshold,
        "robust mode: re-arm on an off-tool moment change above this [Nm]; 0 = off",
        finite_in(0.0, 1e3),
    ),
    ParameterSpec(
        "rise_factor",
        _D.rise_factor,
        "robust mode: re-arm on F_w of an active axis rising this many times; 0 = off",
        finite_in(0.0, 1e3),
    ),
    ParameterSpec("rise_lag", _D.rise_lag, "robust mode: ... over this lag [s]", finite_in(1e-5, 10.0)),
    ParameterSpec(
        "poll_period",
        0.0,
        "0: a step as each input arrives (lockstep); > 0 (real time): inputs taken every this "
        "long [s], one wake per poll and bounded memory on a machine short of CPU",
        finite_in(0.0, 0.1),
        read_only=True,
    ),
    TRANSPORT_PARAMETER,
)

SPECTRUM_LAYOUT = (("F_w_x,F_w_y,F_w_z", 3, 3),)
"""``~/spectrum`` (Float64MultiArray): the per-axis 10-100 Hz band amplitude F_w [N]."""


class ContactClassifierNode(Node):
    """Pair the wrench and the joint state by stamp, :meth:`ContactClassifierStage.step`, publish."""

    def __init__(self, name: str = "contact_classifier", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._values = declare_parameters(self, PARAMETERS, self._apply)
        self.stage = ContactClassifierStage(self._values)
        self._wrench: dict[int, np.ndarray] = {}  # stamp -> wrench as received (libfranka sign) [N, Nm]
        self._joints: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # stamp -> (q, dq)
        self.step_times = StepTimes()  # stage step wall time [s]

        fast = self._values["transport"] == "fast"
        self.pub_state = Outlet(self, UInt8Codec(), "~/state", STATE_QOS, fast)
        self.pub_spectrum = Outlet(
            self, Float64MultiArrayCodec(3, SPECTRUM_LAYOUT), "~/spectrum", STATE_QOS, fast
        )
        self.pub_event = self.create_publisher(DiagnosticStatus, "~/event", 50)
        wrench_codec, joint_codec = WrenchStampedCodec(BASE_FRAME), JointStateCodec(7, 7, 7)
        self._polled: PolledInputs | None = None
        period = float(self._values["poll_period"])
        if period > 0.0:
            self._polled = PolledInputs(self)
            self._polled_samples: list[tuple[int, int, Any]] = []
            self._polled.add(wrench_codec, topics.EXTERNAL_WRENCH, self._hold(0), fast)
            self._polled.add(joint_codec, topics.JOINT_STATES, self._hold(1), fast)
            self.create_timer(period, self._poll)
        else:
            subscribe(self, wrench_codec, topics.EXTERNAL_WRENCH, self._on_wrench, STATE_QOS, fast)
            subscribe(self, joint_codec, topics.JOINT_STATES, self._on_joint_state, STATE_QOS, fast)
        self.create_service(Trigger, "~/reset", self._on_reset)

    # -- the stage's state -----------------------------------------------------------------
    @property
    def detector(self) -> ContactDetector:
        return self.stage.detector

    @property
    def steps(self) -> int:
        return self.stage.steps

    @property
    def first_ns(self) -> int | None:
        return self.stage.first_ns

    @property
    def _last_ns(self) -> int:
        return self.stage.last_ns

    @property
    def events(self) -> deque[ContactEvent]:
        return self.stage.events

    # -- parameters ----------------------------------------------------------------------
    def _apply(self, changed: dict[str, Any]) -> None:
        if hasattr(self, "stage"):
            self.stage.configure(changed)  # ValueError -> refused with the reasons
        self._values = {**self._values, **changed}

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.stage.reset()
        self._wrench.clear()
        self._joints.clear()
        response.success, response.message = True, "contact classifier reset to FREE"
        return response

    # -- inputs ----------------------------------------------------------------------------
    def _hold(self, kind: int) -> Any:
        held = self._polled_samples

        def hold(sample: Any) -> None:
            held.append((sample.stamp_ns, kind, sample))

        return hold

    def _poll(self) -> None:
        """Every input held since the last poll, in stamp order (a stamp's wrench before its joint
        state), through the same handlers as the per-message path."""
        assert self._polled is not None
        held = self._polled_samples
        held.clear()
        self._polled.drain()
        held.sort(key=lambda entry: (entry[0], entry[1]))
        for _stamp, kind, sample in held:
            if kind == 0:
                self._on_wrench(sample)
            else:
                self._on_joint_state(sample)
        held.clear()

    def destroy_node(self) -> None:
        if self._polled is not None:
            self._polled.destroy()
        super().destroy_node()

    def _on_wrench(self, msg: WrenchSample) -> None:
        try:
            wrench = wrench_vector(msg)
        except MessageRejected as exc:
            self.get_logger().warning(f"wrench refused: {exc}", throttle_duration_sec=1.0)
            return
        stamp = msg.stamp_ns
        self._wrench[stamp] = wrench
        self._try_step(stamp)

    def _on_joint_state(self, msg: JointStateSample) -> None:
        try:
            q = joint_vector(msg, "position")
            dq = joint_vector(msg, "velocity")
        except MessageRejected as exc:
            self.get_logger().warning(f"joint state refused: {exc}", throttle_duration_sec=1.0)
            return
        stamp = msg.stamp_ns
        if stamp in self._joints or stamp <= self._last_ns:
            return  # a republished state (lockstep resend): already used
        self._joints[stamp] = (q, dq)
        self._try_step(stamp)

    def _try_step(self, stamp: int) -> None:
        if stamp not in self._wrench or stamp not in self._joints or stamp <= self._last_ns:
            self._prune(stamp)
            return
        wrench, (q, dq) = self._wrench.pop(stamp), self._joints.pop(stamp)
        t0 = time.perf_counter()
        out = self.stage.step(ClassifierInput(stamp, wrench, q, dq))
        self.step_times.append(time.perf_counter() - t0)
        self._prune(stamp)
        self.pub_state.publish(int(out.state))
        self.pub_spectrum.publish(out.spectrum)
        if out.event is not None:
            self.pub_event.publish(self._event_message(out.event))

    def _prune(self, stamp: int) -> None:
        for store in (self._wrench, self._joints):
            for old in [s for s in store if s < stamp - 50_000_000]:  # 50 ms without a partner
                del store[old]

    # -- outputs ---------------------------------------------------------------------------
    def _event_message(self, e: ContactEvent) -> DiagnosticStatus:
        msg = DiagnosticStatus()
        msg.name = "contact_classifier"
        msg.hardware_id = "panda"
        msg.message = event_message(e)
        values = event_values(e, self.detector.params)
        msg.level = DiagnosticStatus.WARN if values["label"] == "collision" else DiagnosticStatus.OK
        msg.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return msg


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    run_single(ContactClassifierNode, args)
