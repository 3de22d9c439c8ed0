"""The node graph of each experiment family: which nodes run and which topics join them.

``python -m pandahrc.report.node_graphs doc/node_graphs.png`` draws the figure the README shows.
The graphs are the chains the scenarios build (:func:`pandahrc.scenarios.chain.run_chain`, the
stiction experiments' :func:`pandahrc.experiments.stiction.motion.run_motion`, the contact
episodes' :func:`pandahrc.experiments.contact.episode.run_episode`, the safety experiments'
:mod:`pandahrc.experiments.safety.node_graph`, Paper VI's
:func:`pandahrc.experiments.mpvi.run.run_mpvi` (its reference goes to the node's
``~/reference_trajectory`` before the first state), the teaching
session's :func:`pandahrc.experiments.teach.session.chain_spec`); every topic name comes from
:mod:`pandahrc.ros.topics` or the node that owns it.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pandahrc.ros import topics

Edge = tuple[str, str, str]  # publisher node, subscriber node, topic


@dataclass(frozen=True)
class Graph:
    title: str
    nodes: dict[str, tuple[float, float]]  # name -> box centre (axes fraction)
    edges: tuple[Edge, ...]


HW = "hardware_node"
GRAPHS = (
    Graph(
        "impedance_push (foundation)",
        {HW: (0.2, 0.5), "cartesian_impedance_controller": (0.75, 0.75), "scripted_wrench": (0.75, 0.25)},
        (
            (HW, "cartesian_impedance_controller", topics.JOINT_STATES),
            ("cartesian_impedance_controller", HW, topics.TORQUE_COMMAND),
            (HW, "scripted_wrench", topics.JOINT_STATES),
            ("scripted_wrench", HW, topics.APPLIED_WRENCH),
        ),
    ),
    Graph(
        "stiction_* (Paper I)",
        {HW: (0.2, 0.5), "stiction_nullspace_controller": (0.75, 0.75), "experiment_person": (0.75, 0.25)},
        (
            (
                HW,
                "stiction_nullspace_controller",
                f"{topics.JOINT_STATES}, external_joint_torques, desired_joint_states",
            ),
            ("stiction_nullspace_controller", HW, f"{topics.VELOCITY_COMMAND} | {topics.TORQUE_COMMAND}"),
            (HW, "experiment_person", f"{topics.JOINT_STATES}, current_pose"),
            ("experiment_person", HW, topics.APPLIED_WRENCH),
            (
                "experiment_person",
                "stiction_nullspace_controller",
                "/contact_classifier/state (scripted label)",
            ),
        ),
    ),
    Graph(
        "contact_* (Paper II)",
        {
            HW: (0.2, 0.5),
            "cartesian_impedance_controller": (0.75, 0.85),
            "contact_classifier": (0.75, 0.15),
            "contact_episode_inputs": (0.75, 0.5),
        },
        (
            (HW, "cartesian_impedance_controller", topics.JOINT_STATES),
            ("cartesian_impedance_controller", HW, topics.TORQUE_COMMAND),
            ("contact_episode_inputs", "cartesian_impedance_controller", "reference_trajectory (once)"),
            (HW, "contact_classifier", f"{topics.JOINT_STATES}, external_wrench"),
            (HW, "contact_episode_inputs", f"{topics.JOINT_STATES}, current_pose, gt contact_wrench"),
            ("contact_episode_inputs", HW, topics.APPLIED_WRENCH),
        ),
    ),
    Graph(
        "cbf_* (Papers IV, V)",
        {
            HW: (0.2, 0.5),
            "cartesian_impedance_controller": (0.75, 0.88),
            "cbf_safety_filter": (0.75, 0.55),
            "experiment_person": (0.75, 0.12),
            "experiment_obstacle": (0.3, 0.12),
        },
        (
            (HW, "cartesian_impedance_controller", f"{topics.JOINT_STATES}, current_pose"),
            ("cartesian_impedance_controller", "cbf_safety_filter", "nominal_torque (remapped), status"),
            ("cbf_safety_filter", HW, topics.TORQUE_COMMAND),
            (HW, "cbf_safety_filter", f"{topics.JOINT_STATES}, external_joint_torques"),
            (HW, "experiment_person", f"{topics.JOINT_STATES}, current_pose"),
            ("experiment_person", HW, topics.APPLIED_WRENCH),
            ("experiment_obstacle", "cbf_safety_filter", "obstacle_poses/head (Paper V)"),
        ),
    ),
    Graph(
        "mpvi_* (Paper VI)",
        {HW: (0.2, 0.5), "mpvi_controller": (0.75, 0.75), "experiment_person": (0.75, 0.25)},
        (
            (HW, "mpvi_controller", f"{topics.JOINT_STATES}, external_wrench"),
            ("mpvi_controller", HW, topics.TORQUE_COMMAND),
            (HW, "experiment_person", f"{topics.JOINT_STATES}, current_pose"),
            ("experiment_person", HW, topics.APPLIED_WRENCH),
        ),
    ),
    Graph(
        "irlc / bench irlc-ilc (Paper III)",
        {HW: (0.2, 0.5), "cartesian_impedance_controller": (0.75, 0.75), "experiment_person": (0.75, 0.25)},
        (
            (HW, "cartesian_impedance_controller", f"{topics.JOINT_STATES}, current_pose"),
            ("cartesian_impedance_controller", HW, topics.TORQUE_COMMAND),
            ("experiment_person", "cartesian_impedance_controller", "reference_trajectory (learned, once)"),
            (HW, "experiment_person", f"{topics.JOINT_STATES}, current_pose"),
            ("experiment_person", HW, f"{topics.APPLIED_WRENCH} (demonstrator / detent)"),
        ),
    ),
    Graph(
        "teach_session (all papers, make demo)",
        {
            HW: (0.12, 0.55),
            "cartesian_impedance_controller": (0.45, 0.92),
            "cbf_safety_filter": (0.85, 0.6),
            "contact_classifier": (0.45, 0.05),
            "human_operator": (0.12, 0.08),
            "teach_supervisor": (0.85, 0.22),
        },
        (
            (HW, "cartesian_impedance_controller", topics.JOINT_STATES),
            ("cartesian_impedance_controller", "cbf_safety_filter", "nominal_torque, status"),
            ("cbf_safety_filter", HW, topics.TORQUE_COMMAND),
            (HW, "cbf_safety_filter", f"{topics.JOINT_STATES}, external_joint_torques"),
            (HW, "contact_classifier", f"{topics.JOINT_STATES}, external_wrench"),
            (HW, "human_operator", topics.JOINT_STATES),
            ("human_operator", HW, topics.APPLIED_WRENCH),
            ("contact_classifier", "teach_supervisor", "/contact_classifier/state, event"),
            (HW, "teach_supervisor", f"{topics.JOINT_STATES}, current_pose"),
            ("cbf_safety_filter", "teach_supervisor", "/cbf_safety_filter/state"),
            ("teach_supervisor", "cartesian_impedance_controller", "reference_trajectory, gains"),
            ("teach_supervisor", "human_operator", "/human_operator/engage, release"),
        ),
    ),
)


COLUMNS = 4


def draw(path: Path) -> Path:
    """Draw :data:`GRAPHS` in rows of :data:`COLUMNS` into ``path`` (PNG)."""
    from matplotlib.patches import FancyArrowPatch

    from pandahrc.report.plotting import new_figure, save

    columns = min(COLUMNS, len(GRAPHS))
    rows = -(-len(GRAPHS) // columns)
    fig = new_figure(6.0 * columns, 6.5 * rows)
    axes = np.atleast_1d(fig.subplots(rows, columns)).ravel()
    for ax in axes[len(GRAPHS) :]:
        ax.set_axis_off()
    for ax, graph in zip(axes, GRAPHS, strict=False):
        ax.set_axis_off()
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_title(graph.title, fontsize=10)
        pairs: dict[frozenset[str], int] = {}
        for src, dst, topic in graph.edges:
            (x0, y0), (x1, y1) = graph.nodes[src], graph.nodes[dst]
            key = frozenset((src, dst))  # the two directions of a pair bend to opposite sides
            bend = 0.2 * (1 + pairs.get(key, 0) // 2)
            pairs[key] = pairs.get(key, 0) + 1
            arrow = FancyArrowPatch(
                (x0, y0),
                (x1, y1),
                arrowstyle="-|>",
                mutation_scale=12,
                color="tab:blue",
                connectionstyle=f"arc3,rad={bend}",
                shrinkA=28,
                shrinkB=28,
                lw=1.0,
            )
            ax.add_patch(arrow)
            mx, my = (x0 + x1) / 2 + bend * (y1 - y0) * 0.5, (y0 + y1) / 2 - bend * (x1 - x0) * 0.5
            ax.text(
                mx,
                my,
                topic,
                fontsize=6,
                ha="center",
                va="center",
                color="tab:blue",
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
            )
        for name, (x, y) in graph.nodes.items():
            ax.text(
                x,
                y,
                name,
                ha="center",
                va="center",
                fontsize=8,
                bbox={"boxstyle": "round,pad=0.4", "fc": "#eef3f8", "ec": "tab:grey"},
            )
    return save(fig, path)


if __name__ == "__main__":
    print(draw(Path(sys.argv[1] if len(sys.argv) > 1 else "doc/node_graphs.png")))
