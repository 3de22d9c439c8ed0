"""Parameters of the contact detector and classifier (Paper II Secs. 2.2-2.4, 4.1).

The five tuning parameters of the paper are ``N``, ``[w_min, w_max]``, ``F_th`` and ``gamma``
(defaults 500, 10 Hz, 100 Hz, 0.85 N, 6.2). The remaining fields parametrize the contact-time
backward search (Algorithm 1, Lines 4/10), which the paper describes only in words; their
defaults are this implementation's choice and are documented in :mod:`pandahrc.contact.onset`.
The ``robust`` mode's fields (angle, tool and stop tests, hysteresis, merging, re-arm tests in
COLL) are documented in :mod:`pandahrc.contact.classifier` and
:mod:`pandahrc.contact.state_machine`; their defaults were set on development campaigns (seeds
11-13, disjoint from the evaluation seeds), and ``F_th`` and ``stop_rate`` are tuned per campaign
on its tuning split (:mod:`pandahrc.experiments.contact.tuning`). A threshold of 0 switches a robust test off.

Validity (Paper II Sec. 2.2): ``w_max <= 1/(2h)`` (Nyquist) and ``w_min >= 1/(N h)`` (window
length), plus the obvious ones (``N >= 2``, ``w_min < w_max``, at least one DFT bin in the band,
positive finite thresholds). :meth:`ContactParameters.validate` returns every violated rule as a
sentence; :meth:`ContactParameters.checked` raises :class:`ValueError` with all of them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

#: Classification modes: ``paper`` is Algorithm 2 exactly; ``robust`` is this suite's variant
#: (see :mod:`pandahrc.contact.classifier`).
MODES = ("paper", "robust")


@dataclass(frozen=True)
class ContactParameters:
    """Detector + classifier settings, SI units (frequencies in Hz, forces in N, times in s)."""

    N: int = 500  # sliding-window length [samples]
    w_min: float = 10.0  # lowest frequency of the band [Hz]
    w_max: float = 100.0  # highest frequency of the band [Hz]
    F_th: float = 0.85  # detection threshold on the band's L-inf amplitude, Eq. 4 [N]
    gamma: float = 6.2  # Hadamard-quotient threshold, Eq. 6 [-]
    h: float = 1e-3  # sample period [s]
    mode: str = "paper"  # classification mode, one of MODES
    onset_lookback: float = 0.3  # backward search: how far back the force peak may lie (<= N h used) [s]
    onset_tolerance: float = 0.1  # backward search: noise hysteresis on the force [N]
    derivative_window: float = 0.01  # dF/dt at the contact time: forward difference over this [s]
    velocity_floor: float = 5e-3  # |J dq| below this: robot at rest (~5x encoder velocity noise) [m/s]
    cos_collision: float = 0.5  # robust mode: cos of the largest force/-velocity angle of a collision [-]
    release_hold: float = 0.05  # robust mode: F_w <= F_th this long = the direction has stopped [s]
    merge_window: float = 0.02  # robust mode: a new direction with an onset this close joins the last [s]
    tool_radius: float = 0.05  # robust mode: obstacle contacts lie this close to the TCP (fingers 37 mm) [m]
    moment_noise: float = 0.05  # robust mode: moment excess the tool test ignores (estimate's noise) [Nm]
    stop_window: float = 0.02  # robust mode: a collision stops the EE within this after t_c [s]
    stop_rate: float = 10.0  # robust mode: ... at a deceleration >= this x its speed; 0 = no stop test [1/s]
    stop_difference: float = 0.005  # robust mode: velocity difference giving the deceleration [s]
    rearm_settle: float = 0.2  # robust mode: re-arm tests start this long after a collision label [s]
    energy_window: float = 0.1  # robust mode: window of the external energy test [s]
    energy_threshold: float = 0.005  # robust mode: energy a static obstacle cannot give; 0 = off [J]
    moment_threshold: float = 0.3  # robust mode: off-tool moment change; 0 = off [Nm]
    rise_factor: float = 3.0  # robust mode: F_w of an active axis over this x its value rise_lag ago; 0 = off
    rise_lag: float = 0.05  # robust mode: ... (at most rearm_settle) [s]

    # -- derived -------------------------------------------------------------------------
    @property
    def nyquist(self) -> float:
        """``1 / (2 h)`` [Hz]."""
        return 0.5 / self.h

    @property
    def resolution(self) -> float:
        """DFT bin spacing and lowest resolvable frequency ``1 / (N h)`` [Hz]."""
        return 1.0 / (self.N * self.h)

    @property
    def bins(self) -> range:
        """DFT bin indices ``k`` with ``k / (N h)`` in ``[w_min, w_max]``."""
        lo = math.ceil(self.w_min * self.N * self.h - 1e-9)
        hi = math.floor(self.w_max * self.N * self.h + 1e-9)
        return range(max(lo, 0), hi + 1)

    @property
    def hold_samples(self) -> int:
        """Consecutive samples below ``F_th`` before a direction has stopped (paper: 1, i.e. at once)."""
        return self.samples(self.release_hold) if self.mode == "robust" else 1

    @property
    def merge_ns(self) -> int | None:
        """Robust mode: onsets within this of the last classified contact join it [ns]; paper: None."""
        return int(round(self.merge_window * 1e9)) if self.mode == "robust" else None

    def samples(self, seconds: float) -> int:
        """A duration as a whole number of samples (at least 1)."""
        return max(1, int(round(seconds / self.h)))

    # -- validation ----------------------------------------------------------------------
    def validate(self) -> list[str]:
        """Every violated rule as a sentence; empty when the parameters are usable."""
        reasons: list[str] = []
        finite = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("N", "mode")}
        for name, value in finite.items():
            if not isinstance(value, (int, float)) or not math.isfinite(float(value)):
                reasons.append(f"{name} must be a finite number, got {value!r}")
        if reasons:
            return reasons
        if not isinstance(self.N, int) or isinstance(self.N, bool):
            reasons.append(f"N must be an integer number of samples, got {self.N!r}")
            return reasons
        if self.N < 2:
            reasons.append(f"N = {self.N} < 2: a DFT window needs at least 2 samples")
        if self.h <= 0:
            reasons.append(f"sample period h = {self.h} s must be > 0")
            return reasons
        if self.w_min < 0 or self.w_max <= 0:
            reasons.append(f"frequencies must be positive, got w_min = {self.w_min}, w_max = {self.w_max} Hz")
        if self.w_max > self.nyquist:
            reasons.append(
                f"w_max = {self.w_max} Hz is above the Nyquist frequency 1/(2h) = {self.nyquist:g} Hz"
            )
        if self.N >= 2 and self.w_min < self.resolution - 1e-9:
            reasons.append(
                f"w_min = {self.w_min} Hz is below 1/(N h) = {self.resolution:g} Hz, the lowest frequency "
                f"a window of N = {self.N} samples resolves"
            )
        if self.w_min >= self.w_max:
            reasons.append(f"w_min = {self.w_min} Hz must be below w_max = {self.w_max} Hz")
        elif self.N >= 2 and not reasons and len(self.bins) == 0:
            reasons.append(
                f"no DFT bin (spacing {self.resolution:g} Hz) lies in [{self.w_min}, {self.w_max}] Hz"
            )
        if self.F_th <= 0:
            reasons.append(f"F_th = {self.F_th} N must be > 0")
        if self.gamma <= 0:
            reasons.append(f"gamma = {self.gamma} must be > 0")
        if self.mode not in MODES:
            reasons.append(f"mode {self.mode!r} is not one of {list(MODES)}")
        if self.onset_lookback < self.h:
            reasons.append(f"onset_lookback = {self.onset_lookback} s must be at least one sample")
        if self.onset_tolerance < 0:
            reasons.append(f"onset_tolerance = {self.onset_tolerance} N must be >= 0")
        if self.derivative_window < self.h:
            reasons.append(f"derivative_window = {self.derivative_window} s must be at least one sample")
        if self.velocity_floor < 0:
            reasons.append(f"velocity_floor = {self.velocity_floor} m/s must be >= 0")
        if self.release_hold < 0:
            reasons.append(f"release_hold = {self.release_hold} s must be >= 0")
        if self.tool_radius <= 0:
            reasons.append(f"tool_radius = {self.tool_radius} m must be > 0")
        if self.merge_window < 0:
            reasons.append(f"merge_window = {self.merge_window} s must be >= 0")
        if self.moment_noise < 0:
            reasons.append(f"moment_noise = {self.moment_noise} Nm must be >= 0")
        for name in ("stop_rate", "energy_threshold", "moment_threshold"):
            if getattr(self, name) < 0:
                reasons.append(f"{name} = {getattr(self, name)} must be >= 0 (0 switches the test off)")
        if self.rearm_settle < 0:
            reasons.append(f"rearm_settle = {self.rearm_settle} s must be >= 0")
        if self.rise_factor < 0:
            reasons.append(f"rise_factor = {self.rise_factor} must be >= 0 (0 switches the test off)")
        if self.rise_lag > self.rearm_settle:
            reasons.append(
                f"rise_lag = {self.rise_lag} s must not exceed rearm_settle = "
                f"{self.rearm_settle} s (the lagged amplitudes must belong to the collision)"
            )
        for name in ("stop_window", "stop_difference", "energy_window", "rise_lag"):
            if getattr(self, name) < self.h:
                reasons.append(f"{name} = {getattr(self, name)} s must be at least one sample")
        if not -1.0 <= self.cos_collision <= 1.0:
            reasons.append(f"cos_collision = {self.cos_collision} must be in [-1, 1]")
        return reasons

    def checked(self) -> ContactParameters:
        """``self`` if valid, else :class:`ValueError` listing every reason."""
        reasons = self.validate()
        if reasons:
            raise ValueError("; ".join(reasons))
        return self

    def with_values(self, **changes: Any) -> ContactParameters:
        """A copy with ``changes`` applied (not validated; call :meth:`checked`)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_mapping(cls, spec: dict[str, Any] | None) -> ContactParameters:
        """From a scenario ``params`` block; unknown keys are an error; the result is validated."""
        spec = dict(spec or {})
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(spec) - names)
        if unknown:
            raise ValueError(f"unknown contact parameter(s) {unknown}; known: {sorted(names)}")
        typed: dict[str, Any] = {}
        for key, value in spec.items():
            if key == "N":
                typed[key] = int(value)
            elif key == "mode":
                typed[key] = str(value)
            else:
                typed[key] = float(value)
        return cls(**typed).checked()
