"""Operator profiles: the population a simulated person is drawn from, loaded from YAML.

A profile gives, for every trait, a uniform range ``[lo, hi]`` (a single number means a fixed
value). One engagement (grab, move, release) draws one :class:`ArmDraw` from its profile with
the operator's seeded generator. File format (``config/operators/profiles.yaml``):

.. code-block:: yaml

    profiles:
      - name: operator_1
        experience: experienced
        arm_stiffness: [150, 300]      # N/m, hand-arm impedance coupling the hand target to the grip point
        arm_damping: [12, 22]          # Ns/m
        move_duration: [0.8, 1.4]      # s, minimum-jerk duration of the hand (longer = smoother)
        overshoot: [0.0, 0.05]         # fraction of the move overshot and corrected (jerkiness)
        onset_time: [0.15, 0.30]       # s, grip ramp 0 -> 1 (onset rate)
        release_time: [0.20, 0.40]     # s, grip ramp 1 -> 0
        reaction_delay: [0.15, 0.25]   # s, from a decision (engage/release) to the hand acting
        tracking_lag: [0.0, 0.03]      # s, how late the hand follows a moving grip point
        grasp_impulse: [0.01, 0.03]    # Ns, momentum of the hand closing on the link (contact transient)
        tremor_rms: [2.0e-5, 6.0e-5]   # m per axis, physiological tremor in tremor_band
        tremor_band: [8, 12]           # Hz
        direction_error: [0, 5]        # deg, angle between intended and executed push direction
        force_max: 30                  # N, the person never pushes harder

Unknown keys and empty or reversed ranges are errors (:class:`ProfileError`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from pandahrc.ros.yaml_values import load_yaml

DEFAULT_PROFILES = Path(__file__).resolve().parents[2] / "config" / "operators" / "profiles.yaml"


class ProfileError(ValueError):
    """A profile file or entry that cannot be used; the message names the field."""


@dataclass(frozen=True)
class Span:
    """A uniform range ``[lo, hi]`` (``lo == hi``: a fixed value)."""

    lo: float
    hi: float

    def draw(self, rng: np.random.Generator) -> float:
        return float(self.lo) if self.lo == self.hi else float(rng.uniform(self.lo, self.hi))

    @property
    def mid(self) -> float:
        return 0.5 * (self.lo + self.hi)


_TRAITS: dict[str, tuple[float, float, str]] = {
    # name: (lowest allowed, highest allowed, unit)
    "arm_stiffness": (0.0, 5000.0, "N/m"),
    "arm_damping": (0.0, 500.0, "Ns/m"),
    "move_duration": (0.05, 10.0, "s"),
    "overshoot": (0.0, 1.0, "-"),
    "onset_time": (0.0, 5.0, "s"),
    "release_time": (0.0, 5.0, "s"),
    "reaction_delay": (0.0, 2.0, "s"),
    "tracking_lag": (0.0, 0.5, "s"),
    "grasp_impulse": (0.0, 1.0, "Ns"),
    "tremor_rms": (0.0, 0.01, "m"),
    "direction_error": (0.0, 90.0, "deg"),
}


@dataclass(frozen=True)
class OperatorProfile:
    """One population of operators (experienced ... inexperienced)."""

    name: str
    experience: str
    arm_stiffness: Span
    arm_damping: Span
    move_duration: Span
    overshoot: Span
    onset_time: Span
    release_time: Span
    reaction_delay: Span
    tracking_lag: Span
    grasp_impulse: Span
    tremor_rms: Span
    direction_error: Span
    tremor_band: tuple[float, float] = (8.0, 12.0)
    force_max: float = 30.0
    description: str = ""

    @classmethod
    def from_mapping(cls, spec: Mapping[str, Any]) -> OperatorProfile:
        spec = dict(spec)
        name = str(spec.pop("name", "")).strip()
        if not name:
            raise ProfileError(f"operator profile needs a name: {spec}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(spec) - known)
        if unknown:
            raise ProfileError(f"profile {name!r}: unknown keys {unknown}")
        values: dict[str, Any] = {"name": name}
        for trait, (lo_ok, hi_ok, unit) in _TRAITS.items():
            if trait not in spec:
                raise ProfileError(f"profile {name!r}: missing {trait!r} ({unit})")
            raw = spec[trait]
            pair = [raw, raw] if isinstance(raw, (int, float)) else list(raw)
            if len(pair) != 2:
                raise ProfileError(f"profile {name!r}: {trait} must be a number or [lo, hi], got {raw!r}")
            lo, hi = float(pair[0]), float(pair[1])
            if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
                raise ProfileError(f"profile {name!r}: {trait} range [{lo}, {hi}] is empty or not finite")
            if lo < lo_ok or hi > hi_ok:
                raise ProfileError(
                    f"profile {name!r}: {trait} [{lo}, {hi}] {unit} is outside [{lo_ok}, {hi_ok}]"
                )
            values[trait] = Span(lo, hi)
        band = tuple(float(b) for b in spec.get("tremor_band", (8.0, 12.0)))
        if len(band) != 2 or not 0.0 < band[0] < band[1]:
            raise ProfileError(f"profile {name!r}: tremor_band must be [lo, hi] Hz with 0 < lo < hi")
        force_max = float(spec.get("force_max", 30.0))
        if not 0.0 < force_max <= 200.0:
            raise ProfileError(f"profile {name!r}: force_max must be in (0, 200] N")
        values.update(
            experience=str(spec.get("experience", "")),
            tremor_band=band,
            force_max=force_max,
            description=str(spec.get("description", "")),
        )
        return cls(**values)

    def draw(self, rng: np.random.Generator) -> ArmDraw:
        """One engagement's concrete values."""
        return ArmDraw(
            stiffness=self.arm_stiffness.draw(rng),
            damping=self.arm_damping.draw(rng),
            move_duration=self.move_duration.draw(rng),
            overshoot=self.overshoot.draw(rng),
            onset_time=self.onset_time.draw(rng),
            release_time=self.release_time.draw(rng),
            reaction_delay=self.reaction_delay.draw(rng),
            tracking_lag=self.tracking_lag.draw(rng),
            grasp_impulse=self.grasp_impulse.draw(rng),
            tremor_rms=self.tremor_rms.draw(rng),
            direction_error=np.deg2rad(self.direction_error.draw(rng)),
        )


class ArmDraw(NamedTuple):
    """The values of one engagement, SI."""

    stiffness: float  # K_a [N/m]
    damping: float  # D_a [Ns/m]
    move_duration: float  # T [s]
    overshoot: float  # o [-]
    onset_time: float  # T_on [s]
    release_time: float  # T_off [s]
    reaction_delay: float  # tau_r [s]
    tracking_lag: float  # tau_l [s]
    grasp_impulse: float  # J_g [Ns]
    tremor_rms: float  # [m]
    direction_error: float  # [rad]


def load_profiles(path: str | Path | None = None) -> dict[str, OperatorProfile]:
    """Profiles by name, in file order, from ``path`` (default ``config/operators/profiles.yaml``)."""
    file = Path(path) if path is not None else DEFAULT_PROFILES
    try:
        data = load_yaml(file.read_text())
    except OSError as exc:
        raise ProfileError(f"cannot read operator profiles {file}: {exc}") from None
    entries = (data or {}).get("profiles") if isinstance(data, dict) else None
    if not entries:
        raise ProfileError(f"{file}: needs a non-empty 'profiles:' list")
    profiles: dict[str, OperatorProfile] = {}
    for entry in entries:
        profile = OperatorProfile.from_mapping(entry)
        if profile.name in profiles:
            raise ProfileError(f"{file}: duplicate profile name {profile.name!r}")
        profiles[profile.name] = profile
    return profiles
