"""Rendering of a landing (speeds, slip, pressure) to an RGB array, fast enough for video, and the
live window of ``render_mode="human"``.

:class:`LandingRenderer` draws the figure's axes, labels and title once, keeps them as a
background and, per frame, only restores that background and draws the four curves (matplotlib
blitting on the Agg canvas): a few milliseconds per frame instead of a full redraw. The time axis
grows by doubling (10 s, 20 s, 40 s, ...), the only moments the background is redrawn.
"""

from __future__ import annotations

import numpy as np


class LandingRenderer:
    """Frames of one landing at a time; ``frame(history, title)`` returns (H, W, 3) uint8.

    ``history`` rows are (t [s], v_a [m/s], omega r [m/s], slip [-], P_b [bar]).
    """

    def __init__(self, v_max: float = 65.0, p_max_bar: float = 200.0, size: tuple[float, float] = (6, 5), dpi=80):
        # (the figure has its own Agg canvas: pyplot's backend, a human window's, is left as it is)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=size, dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        self.axs = self.fig.subplots(3, 1, sharex=True)
        a0, a1, a2 = self.axs
        kw = dict(animated=True, lw=1.2)
        self.lines = (
            (a0, a0.plot([], [], label="aircraft v_a", **kw)[0], 1),
            (a0, a0.plot([], [], label="wheel omega r", **kw)[0], 2),
            (a1, a1.plot([], [], color="C2", **kw)[0], 3),
            (a2, a2.plot([], [], color="C3", **kw)[0], 4),
        )
        a0.legend(loc="upper right", fontsize=7)
        a0.set_ylim(0.0, v_max)
        a1.set_ylim(-0.05, 1.0)
        a2.set_ylim(-5.0, 1.05 * p_max_bar)
        a0.set_ylabel("speed [m/s]")
        a1.set_ylabel("slip [-]")
        a2.set_ylabel("P_b [bar]")
        a2.set_xlabel("time [s]")
        self.t_window = 10.0
        a2.set_xlim(0.0, self.t_window)
        self.title = self.fig.suptitle("", fontsize=9)
        self.fig.tight_layout()
        self._background = None
        self._title = None

    def frame(self, history: np.ndarray, title: str) -> np.ndarray:
        """The landing so far as an RGB image."""
        h = np.asarray(history, dtype=float).reshape(-1, 5)
        t_end = h[-1, 0] if len(h) else 0.0
        redraw = self._background is None or title != self._title
        while t_end > self.t_window:
            self.t_window *= 2.0
            self.axs[-1].set_xlim(0.0, self.t_window)
            redraw = True
        if redraw:
            self.title.set_text(title)
            self._title = title
            self.canvas.draw()  # animated artists are left out of the background
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        else:
            self.canvas.restore_region(self._background)
        for ax, line, col in self.lines:
            line.set_data(h[:, 0], h[:, col])
            ax.draw_artist(line)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def reset(self) -> None:
        """A new landing: the time axis starts again at 10 s."""
        self.t_window = 10.0
        self.axs[-1].set_xlim(0.0, self.t_window)
        self._background = None


class LiveWindow:
    """A pyplot window showing the frames of :class:`LandingRenderer` (``render_mode="human"``).

    ``show(frame, interval)`` draws the frame and runs the GUI event loop for ``interval`` seconds
    (``plt.pause``), less the time spent since the last call, so that a landing plays in real time.
    Under a non-interactive backend (``MPLBACKEND=Agg``) the window is an off-screen figure:
    nothing is shown, the frames are still drawn. A window the user closed opens again.
    """

    def __init__(self, title: str = "AircraftBrake") -> None:
        self.title = title
        self.fig = None
        self.image = None
        self.frames = 0
        """Frames shown so far."""
        self._last = None

    def show(self, frame: np.ndarray, interval: float) -> None:
        import time

        import matplotlib.pyplot as plt

        if self.fig is None or not plt.fignum_exists(self.fig.number):
            h, w = frame.shape[:2]
            self.fig = plt.figure(figsize=(w / 80, h / 80), dpi=80)
            self.fig.canvas.manager.set_window_title(self.title)
            ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self.image = ax.imshow(frame)
        else:
            self.image.set_data(frame)
        self.frames += 1
        now = time.perf_counter()
        wait = interval if self._last is None else interval - (now - self._last)
        plt.pause(max(1e-3, wait))
        self._last = time.perf_counter()

    def close(self) -> None:
        if self.fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self.fig)
        self.fig = self.image = None


def landing_figure_rgb(history: np.ndarray, title: str, landing: int, rul: float) -> np.ndarray:
    """RGB image (H, W, 3) uint8 of a whole landing; history rows (t, v, omega r, slip, P bar)."""
    return LandingRenderer().frame(history, f"{title}  landing {landing}  true RUL {rul:.3f}")
