"""``teach_session``: a kinesthetic-teaching session that runs the whole suite (``make demo``).

One composed lockstep run (:func:`pandahrc.scenarios.chain.run_chain`, every node in this
process on one EventsExecutor, real DDS topics) of a workcell with the peg-in-hole box of the
task (``task.name``, 7 DOF), a camera on the table and the operator's head:

- ``cartesian_impedance_controller``: the task gains, Paper I's stiction-avoiding null-space
  oscillation (Eq. 18) in the posture task; its torque goes to the safety filter;
- ``cbf_safety_filter`` ``mode: both``: Paper IV's Cartesian filter (the EE stiffens in front of
  the camera) then Paper V's null-space filter (the elbow moves away from the head);
- ``contact_classifier`` (Paper II, embedded sensing only) and ``human_operator`` (the person);
- ``teach_supervisor`` (:mod:`pandahrc.session.script`): the flawed task trajectory hits the box
  rim (labelled collision, the robot holds); the person grabs the robot (labelled cooperation,
  the controller eases guidance: teaching gains), drifts toward the camera and the head, then
  aims and inserts the peg and lets go.

The EE poses from the cooperation label to the release are the demonstration; IRLC (Paper III,
:class:`pandahrc.experiments.learning.campaign.LearningCampaign`) then executes and updates it on
the direct closed loop with the impedance controller's stage (one execution per iteration, from
the configuration where the person took over), until the peg is inserted. With an output
folder (``--output DIR``) the run writes ``DIR/bag`` (every topic, MCAP), ``DIR/report/*.png``,
``DIR/summary.json`` and ``DIR/teach_session.mp4`` (``.gif`` without imageio-ffmpeg; MuJoCo
off-screen, the meshed robot; a missing GL backend is reported in the summary with the package
to install, not as a traceback).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pandahrc.experiments.learning.campaign import LearningCampaign
from pandahrc.experiments.learning.tasks import Task, load_task
from pandahrc.experiments.teach.figure import draw_session_figure
from pandahrc.learning.pose_trajectory import PoseTrajectory
from pandahrc.model.dynamics import RobotModel
from pandahrc.ros import topics
from pandahrc.safety.capsules import DEFAULT_LINKS, RobotCapsules, link_capsules
from pandahrc.safety.protected import HAND_LINKS, scene_tool_capsule, tool_capsule
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.scenarios.loader import config_dir
from pandahrc.session.log import SessionLog


def _sphere(obj: dict[str, Any]) -> list[float]:
    return [float(x) for x in obj["pos"]] + [float(obj["size"][0])]


def session_scene(task: Task, spec: dict[str, Any]) -> dict[str, Any]:
    """The task's scene (box, peg) plus the scenario's extra objects (camera, head)."""
    scene = task.scene_spec()
    scene["objects"] = list(scene.get("objects") or []) + list(spec.get("objects") or [])
    return scene


def chain_spec(spec: dict[str, Any], task: Task, scene: dict[str, Any]) -> dict[str, Any]:
    """The composed chain of the session (hardware, controller, filter, classifier, person, script)."""
    gains = task.impedance_gains()
    K = [float(x) for x in gains.stiffness]
    D = [float(x) for x in gains.damping_vector()]
    obstacles = [o for o in spec.get("objects") or [] if o.get("obstacle")]
    spheres = [x for o in obstacles for x in _sphere(o)]
    names = [str(o["name"]) for o in obstacles]
    imp = dict(spec.get("impedance") or {})
    filt = dict(spec.get("safety_filter") or {})
    if filt.get("protected_geometry") == "hand" and scene.get("tool") and "protected_tool" not in filt:
        filt["protected_tool"] = scene_tool_capsule(scene["tool"])  # the held peg: one more row
    q0 = [float(x) for x in task.spec["plant"]["q0"]]
    hole = task.hole
    return {
        "duration": float(spec["duration"]),
        "scene": scene,
        "hardware": {"q0": q0, "wait_for_applied_wrench": True, **(spec.get("hardware") or {})},
        "nodes": [
            {
                "type": "cartesian_impedance_controller",
                "remap": {topics.TORQUE_COMMAND: "/cbf_safety_filter/nominal_torque"},
                "parameters": {"stiffness": K, "damping": D, "q_nullspace": q0, **imp},
            },
            {
                "type": "cbf_safety_filter",
                "parameters": {
                    "mode": "both",
                    "dof": 7,
                    "stiffness": K,
                    "damping": D,
                    "nullspace_stiffness": float(imp.get("nullspace_stiffness", 10.0)),
                    "q_desired": q0,
                    "sphere_obstacles": spheres,
                    "obstacle_names": names,
                    **filt,
                },
            },
            {"type": "contact_classifier", "parameters": dict(spec.get("classifier") or {})},
            {"type": "human_operator", "parameters": _operator_parameters(spec)},
            {
                "type": "teach_supervisor",
                "parameters": {
                    "script": yaml.safe_dump(spec["script"]),
                    "hole_axis": [float(x) for x in hole.center],
                    "tip_offset": float(hole.tip_offset),
                    "task_stiffness": K,
                    "task_damping": D,
                    "teach_stiffness": [float(x) for x in spec["teach"]["stiffness"]],
                    "teach_damping": [float(x) for x in spec["teach"]["damping"]],
                },
            },
        ],
    }


def _operator_parameters(spec: dict[str, Any]) -> dict[str, Any]:
    params = dict(spec.get("operator") or {})
    if params.get("profiles_file") and not Path(params["profiles_file"]).is_absolute():
        params["profiles_file"] = str(config_dir() / params["profiles_file"])
    return params


def _collect(nodes: dict[str, Any], probe: Any, hw: Any) -> dict[str, Any]:
    return _collected(nodes["teach_supervisor"], probe.series)


def _collected(sup: Any, series: dict[str, Any]) -> dict[str, Any]:
    """What the session keeps of a run: the supervisor's logs, the joint states and EE poses."""
    t_js, js = series[topics.JOINT_STATES].arrays()
    t_pose, pose = series[topics.CURRENT_POSE].arrays()
    return {
        "log": sup.log,
        "script": sup.script.log,
        "joint_t": t_js,
        "q": js[:, :7] if js.size else np.zeros((0, 7)),
        "pose_t": t_pose,
        "pose": pose,
    }


def _first_event(
    events: list[dict[str, str]], label: str, after: float | None = None
) -> dict[str, Any] | None:
    for e in events:
        if e.get("label") != label:
            continue
        t = float(e.get("detection_time", "nan"))
        if after is not None and t < after:
            continue
        return {
            "label": label,
            "transition": e.get("message"),
            "detection_time": t,
            "contact_time": float(e.get("contact_time", "nan")),
            "delay": float(e.get("delay", "nan")),
            "directions": e.get("directions"),
        }
    return None


def clearances(
    q: np.ndarray, obstacles: list[dict[str, Any]], tool: list[float] | None = None, every: int = 1
) -> dict[str, float]:
    """Min over time of the surface distance between the robot and each sphere obstacle [m]: the
    capsules of links 1-7, the hand, both fingers and the held ``tool`` (a tool capsule)."""
    model = RobotModel()
    geometry = link_capsules(model.description.urdf, (*DEFAULT_LINKS, *HAND_LINKS))
    if tool:
        geometry.append(tool_capsule(tool))
    caps = RobotCapsules(model, geometry=geometry)
    out = {str(o["name"]): math.inf for o in obstacles}
    zeros = np.zeros(7)
    for k in range(0, len(q), every):
        caps.update(q[k], zeros)
        for o in obstacles:
            c, r = np.asarray(o["pos"], dtype=float), float(o["size"][0])
            for _, a, b, rad in caps.segments():
                ab = b - a
                s = float(np.clip(np.dot(c - a, ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0))
                d = float(np.linalg.norm(a + s * ab - c)) - rad - r
                out[str(o["name"])] = min(out[str(o["name"])], d)
    return out


def _safety_summary(log: SessionLog, names: list[str], rows_per_obstacle: int = 1) -> dict[str, Any]:
    """The filter's ``~/state`` over the run; ``rows_per_obstacle``: Cartesian rows per obstacle
    (3 with ``protected_geometry: hand``: the hand and both fingers, 4 with the held tool;
    obstacle-major)."""
    rows, col, first_h = log.safety_matrix()
    if rows.shape[0] == 0:
        return {"steps": 0}
    n_cart = len(names) * rows_per_obstacle
    h_cart = rows[:, first_h : first_h + n_cart]
    h_ns = rows[:, first_h + n_cart :]
    per = rows_per_obstacle
    return {
        "steps": int(rows.shape[0]),
        "h_min": float(np.nanmin(rows[:, col["h_min"]])),
        "h_min_cartesian": {
            n: float(np.nanmin(h_cart[:, i * per : (i + 1) * per])) for i, n in enumerate(names)
        },
        "h_min_nullspace": float(np.nanmin(h_ns)) if np.isfinite(h_ns).any() else None,
        "active_time": float(np.sum(rows[:, col["active"]] > 0.5) * 1e-3),
        "tank_energy_min": float(np.nanmin(rows[:, col["tank_energy"]])),
        "tank_energy_final": float(rows[-1, col["tank_energy"]]),
        "fallbacks": int(rows[-1, col["fallback_count"]]),
        "solve_time_median": float(np.nanmedian(rows[:, col["solve_time"]])),
        "max_translational_stiffness": float(np.nanmax(rows[:, col["K_x"] : col["K_z"] + 1])),
        "nullspace_stiffness_range": [
            float(np.nanmin(rows[:, col["k_n"]])),
            float(np.nanmax(rows[:, col["k_n"]])),
        ],
    }


def _irlc(
    spec: dict[str, Any], task: Task, demo: PoseTrajectory, q_start: np.ndarray, seed: int, progress: bool
) -> tuple[dict[str, Any], list[Any]]:
    """IRLC iterations on the demonstration, from the configuration where the person took over."""
    irlc_spec = copy.deepcopy(task.spec)
    irlc_spec.setdefault("plant", {})["q0"] = [float(x) for x in q_start]
    irlc_spec["plant"]["sensing"] = str(spec.get("sensing") or irlc_spec["plant"].get("sensing") or "ideal")
    scene = irlc_spec.setdefault("scene", {})
    scene["objects"] = list(scene.get("objects") or []) + [
        o for o in spec.get("objects") or [] if o.get("collide", True)
    ]
    irlc_task = Task(name=task.name, kind=task.kind, spec=irlc_spec, dof=7)
    n = int((spec.get("irlc") or {}).get("iterations", 3))
    stop = bool((spec.get("irlc") or {}).get("stop_when_completed", False))
    campaign = LearningCampaign(irlc_task, demo, "irlc", seed=seed)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, desc="IRLC executions", unit="it", leave=False)

    def on_iteration(report: Any, rec: Any, ref: Any) -> None:
        if bar is not None:
            bar.update(1)

    t0 = time.perf_counter()
    reports = campaign.run(n, stop_when_completed=stop, on_iteration=on_iteration)
    if bar is not None:
        bar.close()
    completed_at = next((r.iteration for r in reports if r.completed), None)
    return {
        "executions": len(reports),
        "completed": bool(reports) and bool(reports[-1].completed),
        "first_completed_iteration": completed_at,
        "completed_per_iteration": [bool(r.completed) for r in reports],
        "dV": [r.dV for r in reports],
        "V": [r.V for r in reports],
        "tracking_error": [r.tracking_error for r in reports],
        "final_depth": [r.final_depth for r in reports],
        "hit": [r.hit for r in reports],
        "detail": [r.detail for r in reports],
        "wall_time": time.perf_counter() - t0,
        "demo_duration": float(demo.duration) if hasattr(demo, "duration") else len(demo) * 1e-3,
    }, reports


def _run_nodes(ctx: ScenarioContext, cspec: dict[str, Any], count: Any) -> tuple[dict[str, Any], Any]:
    from pandahrc.scenarios.chain import run_chain

    chain_ctx = ScenarioContext(
        ctx.name, cspec, ctx.mode, ctx.seed, ctx.record, ctx.progress, ctx.output_dir, ctx.transport
    )

    def count_contacts(nodes: dict[str, Any]) -> None:
        plant = nodes["hardware"].plant
        step = plant.step

        def stepped(*args: Any, **kwargs: Any) -> Any:
            state = step(*args, **kwargs)
            count(state)
            return state

        plant.step = stepped

    chain = run_chain(chain_ctx, collect=_collect, prepare=count_contacts)
    return chain.extra.pop("collected"), chain


def _run_direct(ctx: ScenarioContext, cspec: dict[str, Any], count: Any) -> tuple[dict[str, Any], Any]:
    from pandahrc.experiments.closed_loop import direct_outcome, run_closed_loop, scene_parameter
    from pandahrc.experiments.teach.links import ORDER

    hardware = dict(cspec["hardware"])
    hardware.pop("wait_for_applied_wrench", None)  # the direct loop answers every state anyway
    hardware.update(seed=int(ctx.seed), scene=scene_parameter(cspec["scene"]), clock_mode="lockstep")
    given = {str(e["type"]): dict(e.get("parameters") or {}) for e in cspec["nodes"]}
    nodes: list[tuple[str, Mapping[str, Any]]] = [(t, given[t]) for t in ORDER if t in given]
    trace, hw = run_closed_loop(
        hardware,
        nodes,
        float(cspec["duration"]),
        progress=bool(ctx.progress),
        series=(topics.JOINT_STATES, topics.CURRENT_POSE),
        observe=count,
    )
    return _collected(trace.stages["teach_supervisor"], trace.series), direct_outcome(trace, hw, {})


def run_teach_session(ctx: ScenarioContext) -> ScenarioOutcome:
    """The session ``ctx.via`` nodes (the composed lockstep chain over DDS) or direct (the same
    stages on the closed loop); the same seed gives the same digest and metrics both ways."""
    spec = ctx.spec
    task = load_task(str(spec["task"]), dof=7)
    scene = session_scene(task, spec)
    cspec = chain_spec(spec, task, scene)
    obstacle_names = {str(o["name"]) for o in spec.get("objects") or [] if o.get("obstacle")}
    touched = dict.fromkeys(sorted(obstacle_names), 0)

    def count(state: Any) -> None:
        """Per protected object, the steps any robot geom touches it (the simulator's contacts)."""
        for name in {g for _, g in state.gt_contact_bodies} & obstacle_names:
            touched[name] += 1

    if ctx.via == "direct":
        got, chain = _run_direct(ctx, cspec, count)
    else:
        got, chain = _run_nodes(ctx, cspec, count)
    if ctx.output_dir and spec.get("keep_session_data"):  # raw data, to re-draw without re-running
        import pickle

        Path(ctx.output_dir).mkdir(parents=True, exist_ok=True)
        with open(Path(ctx.output_dir) / "session_data.pkl", "wb") as f:
            pickle.dump(got, f)
    log, script = got["log"], got["script"]
    obstacles = [o for o in spec.get("objects") or [] if o.get("obstacle")]
    names = [str(o["name"]) for o in obstacles]
    d_s = float((spec.get("safety_filter") or {}).get("safety_distance", 0.05))

    collision = _first_event(log.events, "collision")
    cooperation = _first_event(log.events, "cooperation", after=script.grab_decision_at)
    filt = next(e["parameters"] for e in cspec["nodes"] if e["type"] == "cbf_safety_filter")
    clear = clearances(got["q"], obstacles, filt.get("protected_tool"))
    hand = filt.get("protected_geometry") == "hand"
    tool = bool(filt.get("protected_tool"))
    safety = _safety_summary(log, names, (3 + tool) if hand else 1)
    contact_time = {name: steps * 1e-3 for name, steps in touched.items()}
    metrics: dict[str, Any] = {
        "stage1_task": {
            "collision_label": collision["label"] if collision else None,
            "collision": collision,
            "held_at": script.collision_at,
        },
        "stage2_guidance": {
            "cooperation_label": cooperation["label"] if cooperation else None,
            "cooperation": cooperation,
            "grab_decision_at": script.grab_decision_at,
            "release_at": script.release_at,
            "aim_corrections": script.corrections,
            "gain_changes": [{"t": t, "what": w, "accepted": ok} for t, w, ok in log.gain_changes],
            "safety_filter": safety,
            "clearance_min": clear,
            "contact_time": contact_time,
            "protected_geometry": ("hand+tool" if tool else "hand") if hand else "tcp",
            "safety_distance": d_s,
            "gave_up": script.gave_up,
        },
        "classifier_events": [
            {k: e.get(k) for k in ("message", "label", "detection_time", "delay", "directions")}
            for e in log.events
        ],
        "phases": [{"t": t, "phase": p} for t, p in script.phases],
    }
    sim_total = chain.sim_duration
    irlc_reports: list[Any] = []
    demo: PoseTrajectory | None = None
    if len(log.demo_t) > 500 and log.demo_q0 is not None:
        demo = PoseTrajectory.from_samples(
            np.asarray(log.demo_t), np.asarray(log.demo_p), np.asarray(log.demo_quat)
        )
        irlc, irlc_reports = _irlc(spec, task, demo, log.demo_q0, ctx.seed, ctx.progress)
        metrics["stage3_irlc"] = irlc
        sim_total += sum(r.sim_time for r in irlc_reports)
    else:
        metrics["stage3_irlc"] = {"completed": False, "detail": "no usable demonstration was recorded"}
    h_cart = safety.get("h_min_cartesian") or {}
    checks = {
        "collision_labelled_collision": collision is not None and script.collision_at is not None,
        "guidance_labelled_cooperation": cooperation is not None,
        "h_nonnegative_all_obstacles": bool(h_cart)
        and min(h_cart.values()) >= 0.0
        and (safety.get("h_min_nullspace") is None or safety["h_min_nullspace"] >= 0.0),
        "no_obstacle_touched": bool(clear) and min(clear.values()) > 0.0 and not any(contact_time.values()),
        "peg_inserted_after_irlc": bool(metrics["stage3_irlc"].get("completed")),
    }
    metrics["checks"] = checks
    metrics["all_stages_ok"] = all(checks.values())

    extra = dict(chain.extra)
    extra["session_sim_time"] = chain.sim_duration
    extra["digest"] = chain.digest
    if ctx.output_dir:
        out = Path(ctx.output_dir)
        report_dir = out / "report"
        report_dir.mkdir(parents=True, exist_ok=True)
        draw_session_figure(
            got,
            log,
            script.phases,
            obstacles,
            task.hole.center,
            irlc_reports,
            report_dir / "teach_session.png",
            rows_per_obstacle=(3 + tool) if hand else 1,
            protected=_protected(metrics["stage2_guidance"]["protected_geometry"]),
        )
        extra["figure"] = str(report_dir / "teach_session.png")
        extra["video"] = _video(spec, scene, got, out / "teach_session.mp4", ctx.progress)
    extra["headline"] = headline(metrics, extra)
    return ScenarioOutcome(
        metrics=metrics,
        sim_duration=sim_total,
        digest=chain.digest,
        control_command_success_rate=chain.control_command_success_rate,
        extra=extra,
    )


def _video(
    spec: dict[str, Any], scene: dict[str, Any], got: dict[str, Any], path: Path, progress: bool
) -> dict[str, Any]:
    from pandahrc.render.video import RenderUnavailable, render_video

    video = dict(spec.get("video") or {})
    if not video.get("enabled", True):
        return {"written": False, "reason": "disabled (video.enabled: false)"}
    t, q = got["joint_t"], got["q"]
    if len(t) < 2:
        return {"written": False, "reason": "no joint states"}
    t0 = time.perf_counter()
    try:
        path = render_video(
            scene,
            t,
            q,
            path,
            fps=float(video.get("fps", 12.5)),
            size=tuple(video.get("size", (480, 640))),
            camera=tuple(video.get("camera", (1.5, 150.0, -22.0))),
            lookat=tuple(video.get("lookat", (0.4, 0.05, 0.3))),
            progress=progress,
        )
    except RenderUnavailable as exc:
        return {"written": False, "reason": str(exc)}
    return {
        "written": True,
        "path": str(path),
        "wall_time": time.perf_counter() - t0,
        "size_bytes": path.stat().st_size,
    }


def _protected(name: Any) -> str:
    return {"hand+tool": "hand and peg", "hand": "hand"}.get(str(name), "EE")


def _ms(x: float | None) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x * 1e3:.0f} ms"


def headline(metrics: dict[str, Any], extra: dict[str, Any]) -> list[str]:
    """The five lines ``make demo`` prints (one per stage, then the verdict)."""
    s1, s2, s3 = metrics["stage1_task"], metrics["stage2_guidance"], metrics["stage3_irlc"]
    col, coop, sf = s1.get("collision") or {}, s2.get("cooperation") or {}, s2.get("safety_filter") or {}
    h_cart = sf.get("h_min_cartesian") or {}
    lines = [
        f"1 task (Papers I+II): rim hit at {col.get('contact_time', float('nan')):.2f} s, labelled "
        f"{s1.get('collision_label')} after {_ms(col.get('delay'))}; the robot held",
        f"2 guidance (Paper II): grabbed, labelled {s2.get('cooperation_label')} after "
        f"{_ms(coop.get('delay'))}; teaching gains, {len(s2.get('aim_corrections') or [])} aim corrections",
        f"3 safety (Papers IV+V): min h of the {_protected(s2.get('protected_geometry'))} "
        + ", ".join(f"{k} {v:.3f}" for k, v in h_cart.items())
        + f", of the links {sf.get('h_min_nullspace', float('nan')):.3f}; K up to "
        f"{sf.get('max_translational_stiffness', float('nan')):.0f} N/m, tank min "
        f"{sf.get('tank_energy_min', float('nan')):.2f} J, {sf.get('fallbacks')} fallbacks",
    ]
    if "tracking_error" in s3:
        errs = " -> ".join(f"{e * 1e3:.1f}" for e in s3["tracking_error"])
        done = "/".join("yes" if c else "no" for c in s3["completed_per_iteration"])
        lines.append(
            f"4 IRLC (Paper III): {s3['executions']} executions of the {s3['demo_duration']:.1f} s "
            f"demonstration, tracking RMS {errs} mm, peg inserted {done}"
        )
    else:
        lines.append(f"4 IRLC (Paper III): {s3.get('detail')}")
    failed = [k for k, v in metrics["checks"].items() if not v]
    lines.append(
        f"5 every stage as it should: {metrics['all_stages_ok']}"
        + (f" (failed: {', '.join(failed)})" if failed else "")
        + f"; composed chain at {extra.get('chain_real_time_factor') or 0:.2f}x real time"
    )
    return lines


run_teach_session.runs_via = True  # type: ignore[attr-defined]
