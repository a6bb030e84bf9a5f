"""Fit the sensor validation's thresholds: ``brake fit sensors`` (``--check`` verifies).

Every landing of the healthy PID lives of :data:`FIT_SEEDS` (nominal profile, the 32-scenario
pool) and 32 landings of a healthy wheel driven hard (``excited_controller``) go through
:meth:`monitor.sensor_checks.SensorValidator.fit`; the thresholds, and the mean wear and energy
of a healthy landing per configuration, are written to ``monitor/data/sensor_checks.json``, which
the pipeline loads by default. A test reruns it.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from brake_env.threads import configure_threads
from monitor.sensor_checks import SensorValidator

from ..outputs import fit_parser, write_or_check_fit
from . import FIT_SEEDS  # noqa: E402  (the fit seeds of every monitor fit)

"""The healthy PID lives the shipped thresholds are fitted on (disjoint from every evaluation seed)."""


def healthy_traces(seeds=FIT_SEEDS, excited: bool = True):
    """(traces, configs) of every landing of healthy PID lives (nominal profile) of ``seeds`` and,
    with ``excited``, of each of the 32 scenarios under :func:`excited_controller` (a healthy
    wheel driven hard: pressure steps and sweeps, skids and locks) for the first seed."""
    from baselines.fastpath import T_I, T_PM, T_T, T_VM, T_WM
    from baselines.lifetime import iter_lifetime
    from brake_env.params import SCENARIOS, get_scenario
    from monitor.pipeline import SensorTrace

    traces, configs = [], []
    for seed in seeds:
        for summ, res in iter_lifetime("nominal", seed, record=True):
            tr = res.trace
            traces.append(SensorTrace(tr[:, T_T], tr[:, T_VM], tr[:, T_WM], tr[:, T_PM], current=tr[:, T_I]))
            configs.append(get_scenario(summ["scenario"]).config)
    if excited:
        for k, sc in enumerate(SCENARIOS):
            traces.append(excited_landing(sc.name, seeds[0] + k))
            configs.append(sc.config)
    return traces, configs


def excited_controller(t: float) -> float:
    """An open-loop action that sweeps the servo current (a healthy wheel pushed to skids)."""
    import math

    return -0.45 + 0.35 * math.sin(7.0 * t) + 0.2 * math.sin(23.0 * t)


def excited_landing(scenario: str, seed: int):
    """One landing of ``scenario`` under :func:`excited_controller`, as a SensorTrace with the current."""
    import numpy as np

    from brake_env.env import AircraftBrakeEnv
    from monitor.pipeline import SensorTrace

    env = AircraftBrakeEnv(scenario=scenario)
    env.reset(seed=seed)
    c = env.campaign
    rows = [(c.time, *c.last_measurement, c.current)]
    while True:
        _, _, te, tr, _ = env.step(np.array([excited_controller(c.time)], np.float32))
        rows.append((c.time, *c.last_measurement, c.current))
        if te or tr:
            break
    x = np.array(rows)
    return SensorTrace(x[:, 0], x[:, 1], x[:, 2], x[:, 3], current=x[:, 4])


def nominal_landing(traces, configs) -> dict[str, dict[str, float]]:
    """Per configuration, the mean estimated Archard increment (Pa m) and brake energy (J) of a
    healthy landing: what the pipeline books for a landing whose sensors it cannot trust."""
    import numpy as np

    from monitor.pipeline import HUMSPipeline

    per: dict[str, list[tuple[float, float]]] = {}
    pipe = HUMSPipeline(sensor_validator=None, on_invalid="skip")
    n_pid = len(traces) - 32  # the PID lives' landings (the excited ones are not typical landings)
    for tr, cfg in list(zip(traces, configs, strict=True))[:n_pid]:
        g0 = pipe.gamma
        rep = pipe.process(tr, cfg)
        per.setdefault(cfg.name, []).append((rep.gamma - g0, rep.energy))
        if pipe.rul <= 0.0:
            pipe.reset()
    return {c: {"gamma": float(np.mean([g for g, _ in x])), "energy": float(np.mean([e for _, e in x]))}
            for c, x in sorted(per.items())}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    configure_threads()  # the kit's thread settings, before any OpenMP runtime starts
    ap = fit_parser("brake fit sensors", __doc__, "thresholds")
    args = ap.parse_args(argv)
    traces, configs = healthy_traces()
    v = SensorValidator().fit(traces, configs)
    doc = {
        **v.to_dict(),
        "fit_seeds": [FIT_SEEDS.start, FIT_SEEDS.stop],
        "landings": len(traces),
        "nominal_landing": nominal_landing(traces, configs),
    }
    path = args.out or Path(str(resources.files("monitor").joinpath("data/sensor_checks.json")))
    done = f"thresholds from {len(traces)} healthy landings"
    return write_or_check_fit(doc, path, args.check, "sensor-check thresholds", done)


if __name__ == "__main__":
    raise SystemExit(main())
