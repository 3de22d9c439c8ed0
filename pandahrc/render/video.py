"""Render a recorded joint trajectory of the simulated Panda to an animated GIF.

Frames are rendered off-screen by MuJoCo from the same scene the run used (built by
:func:`pandahrc.plant.scene.build_scene`), replaying ``q(t)`` (and the poses of movable
objects, when given) kinematically. GIF needs only Pillow (a matplotlib dependency).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.render.gl_backend import INSTALL_HINT, working_backend


class RenderUnavailable(RuntimeError):
    """No off-screen OpenGL backend; the message says what to install."""


def render_video(
    scene: Mapping[str, Any] | None,
    times: np.ndarray,
    q: np.ndarray,
    out_path: str | Path,
    fps: float = 25.0,
    size: tuple[int, int] = (360, 480),
    movable_poses: Mapping[str, np.ndarray] | None = None,
    camera: Sequence[float] = (1.6, 135.0, -20.0),  # distance [m], azimuth, elevation [deg]
    lookat: Sequence[float] = (0.45, 0.0, 0.35),
    progress: bool = False,
) -> Path:
    """Write ``out_path`` (GIF) from ``q`` (n, 7) sampled at ``times`` (n,) [s]; returns the path.

    Raises :class:`RenderUnavailable` when no GL backend renders on this machine.
    """
    backend = working_backend()
    if backend is None:
        raise RenderUnavailable(INSTALL_HINT)
    os.environ["MUJOCO_GL"] = backend
    import mujoco
    from PIL import Image

    from pandahrc.plant.scene import build_scene

    built = build_scene(scene)
    model = built.model
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, size[0], size[1])
    cam = mujoco.MjvCamera()
    cam.distance, cam.azimuth, cam.elevation = camera
    cam.lookat[:] = lookat
    t = np.asarray(times, dtype=float)
    q = np.asarray(q, dtype=float)
    frame_times = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    frames = []
    iterator: Any = frame_times
    if progress:
        from tqdm import tqdm

        iterator = tqdm(frame_times, desc="render", unit="frame", leave=False)
    for tf in iterator:
        i = min(int(np.searchsorted(t, tf)), len(t) - 1)
        data.qpos[built.qpos_ids] = q[i]
        for name, poses in (movable_poses or {}).items():
            if name in built.mocap_ids:
                data.mocap_pos[built.mocap_ids[name]] = poses[i, :3]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=cam)
        frames.append(Image.fromarray(renderer.render()))
    renderer.close()
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(
        out, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0, optimize=True
    )
    return out
