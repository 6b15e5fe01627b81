"""The envs' ``render_mode="human"``: the rgb frames of :mod:`cubesat_env.viz.frame` in a
matplotlib window (one image artist, updated in place), paced to the env's ``render_fps``.

Needs an interactive matplotlib backend (a display: X11/Wayland, macOS, Windows). Headless
(no display, or ``MPLBACKEND=agg``) the window refuses at construction with RuntimeError; an
env made with ``render_mode="human"`` turns that into one warning at construction and shows
nothing (gymnasium's check_env makes every declared render mode). Headless, use
``render_mode="rgb_array"`` (``gymnasium.wrappers.RecordVideo`` writes mp4 files), or
:mod:`cubesat_env.viz.rerun_log` for the rerun viewer after the run.
"""

from __future__ import annotations

import time

import numpy as np


def interactive_backend() -> str | None:
    """The matplotlib backend if it can open windows, else None (headless or not installed)."""
    try:
        import matplotlib
    except ImportError:
        return None
    backend = matplotlib.get_backend()  # resolves the automatic choice (Agg without display)
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        non_interactive = set(backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE))
    except ImportError:  # matplotlib < 3.9
        non_interactive = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}
    name = backend.lower()
    if name in non_interactive or "inline" in name:
        return None
    return backend


class FrameWindow:
    """A matplotlib window showing rgb frames; ``show(frame, fps)`` draws and paces."""

    def __init__(self, title: str = "cubesat-env"):
        backend = interactive_backend()
        if backend is None:
            raise RuntimeError(
                "render_mode='human' opens a matplotlib window, but no interactive backend "
                "is available (no display, or MPLBACKEND is non-interactive; matplotlib is in "
                "the viz extra): use render_mode='rgb_array' (gymnasium.wrappers.RecordVideo "
                "records mp4 files) or cubesat_env.viz.rerun_log for the rerun viewer")
        import matplotlib.pyplot as plt

        self._plt = plt
        self.title = title
        self._fig = self._image = None
        self._last = 0.0

    def __getstate__(self) -> dict:
        """A copy (deepcopy, pickle) opens its own window at its first frame."""
        return {"title": self.title}

    def __setstate__(self, state: dict) -> None:
        import matplotlib.pyplot as plt

        self._plt, self.title = plt, state["title"]
        self._fig = self._image = None
        self._last = 0.0

    def show(self, frame: np.ndarray, fps: float) -> None:
        """Draw frame ((H, W, 3) uint8) and wait until 1 / fps s after the previous frame."""
        plt = self._plt
        if self._fig is None or not plt.fignum_exists(self._fig.number):
            h, w = frame.shape[:2]
            self._fig = plt.figure(self.title, figsize=(w / 100, h / 100), dpi=100)
            ax = self._fig.add_axes((0, 0, 1, 1))
            ax.set_axis_off()
            self._image = ax.imshow(frame, interpolation="nearest")
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._fig.canvas.draw_idle()
        wait = 1.0 / fps - (time.perf_counter() - self._last)
        plt.pause(max(wait, 1e-3))  # runs the GUI event loop
        self._last = time.perf_counter()

    def close(self) -> None:
        if self._fig is not None:
            self._plt.close(self._fig)
            self._fig = self._image = None
