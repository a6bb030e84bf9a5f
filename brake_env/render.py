"""Matplotlib rendering of a landing (speeds, slip, pressure) to an RGB array."""

from __future__ import annotations

import numpy as np

from .files import atomic_open


def landing_figure_rgb(history: np.ndarray, title: str, landing: int, rul: float) -> np.ndarray:
    """RGB image (H, W, 3) uint8 of the landing so far; history rows (t, v, omega r, slip, P bar)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 5), dpi=80)
    canvas = FigureCanvasAgg(fig)
    axs = fig.subplots(3, 1, sharex=True)
    if len(history):
        t = history[:, 0]
        axs[0].plot(t, history[:, 1], label="aircraft v_a")
        axs[0].plot(t, history[:, 2], label="wheel omega r")
        axs[0].legend(loc="upper right", fontsize=7)
        axs[1].plot(t, history[:, 3], color="C2")
        axs[2].plot(t, history[:, 4], color="C3")
    axs[0].set_ylabel("speed [m/s]")
    axs[1].set_ylabel("slip [-]")
    axs[2].set_ylabel("P_b [bar]")
    axs[2].set_xlabel("time [s]")
    fig.suptitle(f"{title}  landing {landing}  true RUL {rul:.3f}", fontsize=9)
    fig.tight_layout()
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    return img


def main(argv: list[str] | None = None) -> int:
    """``python -m brake_env.render``: one PID landing rendered to a PNG (the env's rgb_array)."""
    import gymnasium as gym
    import matplotlib.image

    from baselines import PIDPolicy

    from . import ENV_ID, cli

    ap = cli.parser("python -m brake_env.render", main.__doc__)
    ap.add_argument("--scenario", type=cli.scenario_name, default="heavy/wet_asphalt", help="scenario config/runway")
    cli.add_seed(ap)
    ap.add_argument("--out", type=cli.output_file, default="landing.png", help="PNG file")
    args = ap.parse_args(argv)
    env = gym.make(ENV_ID, render_mode="rgb_array")
    obs, _ = env.reset(seed=args.seed, options={"scenario": args.scenario})
    pid = PIDPolicy()
    while True:
        obs, _, te, tr, info = env.step(pid(obs))
        if te or tr:
            break
    with atomic_open(args.out, "wb") as f:
        matplotlib.image.imsave(f, env.render(), format="png")
    print(f"{args.out}: {args.scenario}, {info['landing']['stopping_distance_m']:.1f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
