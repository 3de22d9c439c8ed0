"""The teaching session's overview figure (``report/teach_session.png``, the README's first figure)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

PHASE_COLOURS = {
    "TASK": "#4c72b0",
    "HOLD": "#dd8452",
    "GUIDE": "#55a868",
    "RELEASED": "#8172b3",
    "DONE": "#937860",
}


def _phase_spans(phases: list[tuple[float, str]], t_end: float) -> list[tuple[float, float, str]]:
    marks = [(0.0, "TASK"), *phases]
    return [(t, marks[i + 1][0] if i + 1 < len(marks) else t_end, name) for i, (t, name) in enumerate(marks)]


def draw_session_figure(
    got: dict[str, Any],
    log: Any,
    phases: list[tuple[float, str]],
    obstacles: list[dict[str, Any]],
    hole_xy: Any,
    irlc_reports: list[Any],
    path: Path,
    rows_per_obstacle: int = 1,
    protected: str = "EE",
) -> Path:
    """Four panels: EE path (top view), classifier state, safety filter, IRLC iterations.

    ``rows_per_obstacle``: the filter's Cartesian rows per obstacle (obstacle-major; the panel
    draws their minimum), ``protected``: what those rows guard, for the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, pose = got["pose_t"], got["pose"]
    t_end = float(t[-1]) if len(t) else 1.0
    spans = _phase_spans(phases, t_end)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    ax = axes[0, 0]
    for a, b, name in spans:
        m = (t >= a) & (t <= b)
        if np.any(m):
            ax.plot(pose[m, 0], pose[m, 1], color=PHASE_COLOURS.get(name, "k"), lw=2, label=name)
    for o in obstacles:
        c = o["pos"]
        ax.add_patch(plt.Circle((c[0], c[1]), float(o["size"][0]), color="grey", alpha=0.35))
        ax.text(c[0], c[1], o["name"], ha="center", va="center", fontsize=8)
    ax.plot([hole_xy[0]], [hole_xy[1]], "k+", ms=12)
    ax.text(hole_xy[0], hole_xy[1], "  hole", fontsize=8, va="top")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("EE path (top view) by phase")
    ax.axis("equal")
    ax.legend(fontsize=8)

    ax = axes[0, 1]
    events = [e for e in log.events if e.get("detection_time")]
    for a, b, name in spans:
        ax.axvspan(a, b, color=PHASE_COLOURS.get(name, "k"), alpha=0.12)
    z = pose[:, 2] if len(pose) else np.zeros(0)
    ax.plot(t, z, color="k", lw=1.2, label="EE z [m]")
    ax.set_ylabel("EE z [m]")
    ax2 = ax.twinx()
    for e in events:
        te = float(e["detection_time"])
        label = e.get("label", "")
        colour = "tab:red" if label == "collision" else ("tab:green" if label == "cooperation" else "grey")
        ax2.axvline(te, color=colour, ls="--", lw=1)
        ax2.text(
            te,
            0.95,
            f" {e.get('message', '')}",
            color=colour,
            fontsize=7,
            rotation=90,
            va="top",
            transform=ax2.get_xaxis_transform(),
        )
    ax2.set_yticks([])
    ax.set_xlabel("sim time [s]")
    ax.set_title("contact classifier (red: collision, green: cooperation)")

    ax = axes[1, 0]
    rows, col, first_h = log.safety_matrix()
    if rows.shape[0]:
        obstacle_names = [str(o["name"]) for o in obstacles]
        per = rows_per_obstacle
        for i, name in enumerate(obstacle_names):
            h = np.nanmin(rows[:, first_h + i * per : first_h + (i + 1) * per], axis=1)
            ax.plot(rows[:, 0], h, lw=1.5, label=f"h {name} (Cartesian, {protected})")
        n_cart = first_h + len(obstacle_names) * per
        if rows.shape[1] > n_cart and np.isfinite(rows[:, n_cart:]).any():
            h_ns = np.nanmin(np.where(np.isnan(rows[:, n_cart:]), np.inf, rows[:, n_cart:]), axis=1)
            ax.plot(rows[:, 0], h_ns, lw=1.5, label="h min (null space, links)")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylim(-0.1, 1.5)
        ax3 = ax.twinx()
        ax3.plot(rows[:, 0], rows[:, col["tank_energy"]], color="tab:purple", lw=1, ls=":")
        ax3.set_ylabel("tank energy [J] (dotted)")
    ax.set_xlabel("sim time [s]")
    ax.set_ylabel("h [m/s]")
    ax.set_title("safety filter barriers (>= 0 is safe)")
    ax.legend(fontsize=7, loc="lower left")

    ax = axes[1, 1]
    if irlc_reports:
        it = [r.iteration for r in irlc_reports]
        ax.bar(
            np.array(it) - 0.2,
            [r.tracking_error * 1e3 for r in irlc_reports],
            width=0.4,
            label="tracking error RMS [mm]",
        )
        ax.bar(
            np.array(it) + 0.2,
            [r.final_depth * 1e3 for r in irlc_reports],
            width=0.4,
            label="final peg depth [mm]",
        )
        for r in irlc_reports:
            ax.text(r.iteration, 1, "inserted" if r.completed else "not yet", ha="center", fontsize=8)
        ax.set_xticks(it)
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no IRLC iterations", ha="center", transform=ax.transAxes)
    ax.set_xlabel("IRLC iteration")
    ax.set_title("IRLC on the demonstration (Paper III)")
    fig.suptitle("teach_session: task -> collision -> guidance (CBF) -> demonstration -> IRLC")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
