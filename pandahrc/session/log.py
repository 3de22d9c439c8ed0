"""What the teaching session's supervisor saw, for the summary and the figure (no rclpy)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SessionLog:
    """Everything the supervisor logged (sim time [s])."""

    events: list[dict[str, str]] = field(default_factory=list)  # classifier events (values + t)
    safety_rows: list[list[float]] = field(default_factory=list)  # [t, *safety filter ~/state]
    safety_labels: list[str] = field(default_factory=list)  # the fixed leading labels of ~/state
    demo_t: list[float] = field(default_factory=list)
    demo_p: list[np.ndarray] = field(default_factory=list)
    demo_quat: list[np.ndarray] = field(default_factory=list)
    demo_q0: np.ndarray | None = None  # q at the first demonstration sample [rad]
    gain_changes: list[tuple[float, str, bool]] = field(default_factory=list)  # t, which, accepted

    def safety_matrix(self) -> tuple[np.ndarray, dict[str, int], int]:
        """``(rows, column of each label, first h column)``; rows padded with NaN.

        The number of null-space barrier rows changes with the links near an obstacle, so the
        rows are padded to the widest. Column 0 is t.
        """
        labels = [lab for lab in self.safety_labels if lab != "h..."]
        col = {lab: i + 1 for i, lab in enumerate(labels)}
        if not self.safety_rows:
            return np.zeros((0, 1 + len(labels))), col, 1 + len(labels)
        width = max(len(r) for r in self.safety_rows)
        rows = np.full((len(self.safety_rows), width), np.nan)
        for i, r in enumerate(self.safety_rows):
            rows[i, : len(r)] = r
        return rows, col, 1 + len(labels)
