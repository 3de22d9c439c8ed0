"""Off-screen rendering of simulated runs (MuJoCo renderer, no display needed)."""

from pandahrc.render.video import RenderUnavailable, render_video

__all__ = ["RenderUnavailable", "render_video"]
