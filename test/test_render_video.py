"""Off-screen video of a joint trajectory (skipped with the install hint when no GL backend works)."""

import numpy as np
import pytest

from pandahrc.model.limits import Q_READY
from pandahrc.render import RenderUnavailable, render_video
from pandahrc.render.gl_backend import working_backend


def test_renders_an_animated_gif(tmp_path):
    if working_backend() is None:
        pytest.skip("no off-screen GL backend on this machine (see pandahrc.render.gl_backend)")
    t = np.linspace(0.0, 1.0, 101)
    q = np.tile(Q_READY, (101, 1))
    q[:, 0] = np.linspace(-0.5, 0.5, 101)
    out = render_video({"floor": True}, t, q, tmp_path / "run.gif", fps=10, size=(120, 160))
    from PIL import Image

    img = Image.open(out)
    assert img.n_frames == 11
    assert out.stat().st_size > 1000


def test_missing_backend_gives_the_install_hint(monkeypatch, tmp_path):
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")
    with pytest.raises(RenderUnavailable, match="apt-get install"):
        render_video({}, np.array([0.0, 0.1]), np.tile(Q_READY, (2, 1)), tmp_path / "x.gif")
