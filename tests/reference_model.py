"""An independent reference of the landing model, written from ``shared/spec/model.md``.

Continuous-time ODE of spec sections 2-4 integrated with ``scipy.integrate.solve_ivp``
(Radau, tight tolerances), driven by a recorded servo-current trace (one value per
control period). It shares no code with ``brake_env.kernels``: only the parameter
values (``ModelParams``, the scenario, the landing's mu_b level) are read from the kit.

States y = [x, v, omega, z, zdot, P, Pdot, E_brake, E_slip, E_drag, W_thrust, gamma].

The reference of the long landings (ice: about 13,000 control periods, 50 s of Radau each) is
stored in ``tests/data/radau_references.json``, with the PID currents that drove it summarized,
so that the suite compares the kernels with it without integrating it again; the dry landings
are integrated in the tests and compared with the file too. Rerun it from the repository root::

    python tests/reference_model.py --check   # recompute every case and compare (about 2 min)
    python tests/reference_model.py --write   # after a change of the PID's currents
    python tests/reference_model.py --steps   # the distance error at other physics steps (seconds)
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

G = 9.81  # spec: gravity, m/s^2

X, V, W, Z, ZD, P, PD, EB, ES, ED, WT, GAM = range(12)


class Reference:
    """The spec's equations for one landing (SI)."""

    def __init__(self, scenario, model, mu_level: float, wear_multiplier: float = 1.0):
        w, a, t, act, b = model.wheel, model.aero, model.thrust, model.actuator, model.brake
        s = w.load_share
        self.m = s * scenario.config.mass
        self.v0 = scenario.config.touchdown_speed
        self.th = (scenario.runway.th1, scenario.runway.th2, scenario.runway.th3)
        self.rbar, self.J, self.kz, self.cz = w.radius, w.inertia, w.vertical_stiffness, w.vertical_damping
        self.lift = s * 0.5 * a.air_density * a.reference_area * a.lift_coefficient
        self.drag = s * 0.5 * a.air_density * a.reference_area * a.drag_coefficient
        self.t0, self.vt = s * t.static_idle_thrust, t.fade_speed
        self.act = act
        self.wn, self.zeta = 2 * math.pi * act.natural_frequency, act.damping_ratio
        self.kb, self.reff = b.torque_gain, b.effective_radius
        cls = scenario.config.payload_class
        self.mu_level, self.sa, self.sb = mu_level, b.shape_slope[cls], b.shape_curvature[cls]
        self.wmult = wear_multiplier

    # -- spec section 3: servo valve static map ------------------------------------------------
    def commanded_pressure(self, current: float) -> float:
        a = self.act
        u = min(max((current - a.dead_band_current) / (a.saturation_current - a.dead_band_current), 0.0), 1.0)
        return a.max_pressure * ((1 - a.gain_curvature) * u + a.gain_curvature * u * u)

    # -- spec sections 2 and 4 -------------------------------------------------------------------
    def mu_runway(self, lam: float) -> float:
        th1, th2, th3 = self.th
        m = th1 * (1 - math.exp(-th2 * abs(lam))) - th3 * abs(lam)
        return m if lam >= 0 else -m

    def mu_brake(self, v: float) -> float:
        sn = min(max(v / self.v0, 0.0), 1.0)
        return self.mu_level * (1 + self.sa * (sn - 0.5) + self.sb * (sn * sn - 1 / 3))

    def forces(self, y):
        x, v, w, z, zd, p = y[:6]
        fz = max(0.0, self.kz * z + self.cz * zd)
        r = self.rbar - z
        lam = min(1.0, max(-1.0, 1 - w * r / max(v, 1e-3)))
        fx = fz * self.mu_runway(lam)
        tb = self.kb * self.mu_brake(v) * p
        drag = self.drag * v * v
        thrust = self.t0 * max(0.0, 1 - v / self.vt)
        return fz, r, fx, tb, drag, thrust

    def rhs(self, t, y, p_in):
        x, v, w, z, zd, p, pd = y[:7]
        fz, r, fx, tb, drag, thrust = self.forces(y)
        dv = (-fx - drag + thrust) / self.m
        dw = (r * fx - tb) / self.J
        if w <= 0.0 and dw < 0.0:
            dw = 0.0  # spec: omega >= 0; the brake holds a stopped wheel (static friction)
        dzd = G - (self.lift * v * v + fz) / self.m
        dpd = self.wn**2 * (p_in - p) - 2 * self.zeta * self.wn * pd
        return [
            v, dv, dw, zd, dzd, pd, dpd,
            tb * w,  # brake energy
            fx * (v - w * r),  # tire slip energy
            drag * v,
            thrust * v,
            self.wmult * p * w * self.reff,  # Archard, spec eq. 8
        ]  # fmt: skip

    def initial_state(self) -> np.ndarray:
        z0 = max(0.0, (self.m * G - self.lift * self.v0**2) / self.kz)
        y = np.zeros(12)
        y[V], y[Z], y[W] = self.v0, z0, self.v0 / (self.rbar - z0)
        return y

    def kinetic_energy(self, y) -> float:
        return 0.5 * self.m * y[V] ** 2 + 0.5 * self.J * y[W] ** 2


def fly(ref: Reference, currents, control_period: float, delay: float, stop_speed: float = 1.0, rtol=1e-9):
    """Integrate the landing under the recorded currents (A, one per control period).

    The commanded pressure of period k reaches the valve ``delay`` later (spec: transport
    delay); the pressure stays in [0, P_max] (an event restarts at the bound with the rate
    cut). Stops when v reaches ``stop_speed``; returns (t_stop, y_stop).
    """
    y = ref.initial_state()
    pmax = ref.act.max_pressure
    cmds = [ref.commanded_pressure(c) for c in currents]
    # piecewise-constant valve input: command k acts on [k T + delay, (k + 1) T + delay)
    edges = []
    for k in range(len(cmds)):
        edges.append((k * control_period + delay, cmds[k]))
    times = [0.0] + [e for e, _ in edges]
    inputs = [0.0] + [c for _, c in edges]

    def stop(t, y, p_in):
        return y[V] - stop_speed

    stop.terminal, stop.direction = True, -1

    def floor(t, y, p_in):  # 1 Pa below the bound: an exact 0 (released brake) does not fire it
        return y[P] + 1.0

    floor.terminal, floor.direction = True, -1

    def ceil(t, y, p_in):
        return y[P] - pmax - 1.0

    ceil.terminal, ceil.direction = True, 1

    def wheel_stop(t, y, p_in):
        return y[W] + 1e-9

    wheel_stop.terminal, wheel_stop.direction = True, -1

    for k in range(len(times)):
        t_a = times[k]
        t_b = times[k + 1] if k + 1 < len(times) else times[k] + 600.0
        p_in = inputs[k]
        while t_a < t_b - 1e-12:
            sol = solve_ivp(
                ref.rhs, (t_a, t_b), y, method="Radau", rtol=rtol, atol=_atol(y), args=(p_in,),
                events=(stop, floor, ceil, wheel_stop), dense_output=False,
            )  # fmt: skip
            y = sol.y[:, -1].copy()
            t_a = sol.t[-1]
            if sol.status == 1:
                if sol.t_events[0].size:
                    return float(sol.t_events[0][0]), sol.y_events[0][0]
                if sol.t_events[3].size:
                    y[W] = 0.0
                else:
                    y[P] = 0.0 if sol.t_events[1].size else pmax
                    y[PD] = 0.0
    raise RuntimeError("the landing did not stop within the recorded currents")


def _atol(y):
    a = np.full(12, 1e-9)
    a[P], a[PD] = 1e-3, 1e-1  # Pa, Pa/s
    a[EB:] = 1e-6
    return a


# ---- the stored references ----------------------------------------------------------------------
REFERENCE_FILE = Path(__file__).parent / "data" / "radau_references.json"
CASES = ("light/dry_asphalt", "heavy/dry_asphalt", "light/ice", "heavy/ice")
"""The landings of ``test_references.py`` (the PID from seed 0 on each), all stored."""
CHECK_RTOL = 1e-7
"""``--check``: a recomputed distance or energy within this relative tolerance of the file. Radau at
rtol 1e-9 reproduces to about 1e-12 on one machine; other CPUs and scipy builds round differently."""
CURRENTS_RTOL = 1e-9
"""The stored reference holds for the landing's currents when their count is the same and their sum
and sum of squares are within this relative tolerance (last-bit differences between machines pass;
a change of the PID's currents does not, and asks for ``--write``)."""


def currents_summary(currents) -> dict:
    """What identifies the drive of a reference: the number of control periods, the sum and the sum
    of squares of the currents (A, A^2)."""
    c = np.asarray(currents, dtype=float)
    return {"periods": int(c.size), "sum_A": float(c.sum()), "sum_sq_A2": float(np.square(c).sum())}


def matches(summary: dict, stored: dict) -> bool:
    """Whether ``summary`` (:func:`currents_summary`) is the drive of the ``stored`` reference."""
    return summary["periods"] == stored["periods"] and all(
        abs(summary[k] - stored[k]) <= CURRENTS_RTOL * abs(stored[k]) for k in ("sum_A", "sum_sq_A2")
    )


def compute(name: str) -> dict:
    """The reference of case ``name``: the PID's currents from the kernel (seed 0), then Radau."""
    from test_references import pid_currents

    from brake_env.params import ModelParams, get_scenario

    currents, _, mu = pid_currents(name)
    ref = Reference(get_scenario(name), ModelParams(), mu)
    _, y = fly(ref, currents, 0.01, 0.010)
    return {**currents_summary(currents), "mu_level": mu, "distance_m": float(y[X]), "brake_energy_J": float(y[EB])}


def stored(name: str) -> dict:
    """The stored reference of case ``name``."""
    return json.loads(REFERENCE_FILE.read_text())["cases"][name]


STEP_CANDIDATES = (20, 10, 5, 4)
"""Physics sub-steps per control period that ``--steps`` compares (10, a 1 ms step, is the default)."""


def step_errors(substeps=STEP_CANDIDATES) -> list[dict]:
    """The kernel's stopping-distance error against the stored reference of each case when it replays
    the reference's currents at each number of sub-steps (``test_references.replay``), percent."""
    from test_references import pid_currents, replay

    rows = []
    for name in CASES:
        currents, _, mu = pid_currents(name)
        ref = stored(name)
        if not matches(currents_summary(currents), ref):
            raise RuntimeError(f"{name}: the PID's currents are not the stored reference's (rerun --write)")
        row = {"case": name}
        for n in substeps:
            row[n] = 100.0 * (replay(name, currents, mu, n) / ref["distance_m"] - 1.0)
        rows.append(row)
    return rows


def main(argv: list[str]) -> int:
    import scipy

    if argv == ["--steps"]:
        print("| case | " + " | ".join(f"{n} sub-steps ({10 / n:g} ms)" for n in STEP_CANDIDATES) + " |")
        print("|---|" + "---:|" * len(STEP_CANDIDATES))
        for row in step_errors():
            print(f"| {row['case']} | " + " | ".join(f"{row[n]:+.3f} %" for n in STEP_CANDIDATES) + " |")
        return 0
    if argv not in (["--write"], ["--check"]):
        print("usage: python tests/reference_model.py --write | --check | --steps", file=sys.stderr)
        return 2
    cases = {}
    for name in CASES:
        cases[name] = compute(name)
        print(f"{name}: {cases[name]['distance_m']:.6f} m, {cases[name]['periods']} periods", flush=True)
    if argv == ["--write"]:
        doc = {
            "about": "scipy Radau (rtol 1e-9) of the spec's ODE under the PID's currents (seed 0); "
            "written by python tests/reference_model.py --write",
            "scipy": scipy.__version__,
            "cases": cases,
        }
        from brake_env.files import write_json

        REFERENCE_FILE.parent.mkdir(exist_ok=True)
        write_json(REFERENCE_FILE, doc)  # (atomic: temp file, fsync, rename)
        print(f"wrote {REFERENCE_FILE}")
        return 0
    bad = []
    for name, new in cases.items():
        old = stored(name)
        if not matches(new, old):
            bad.append(f"{name}: the PID's currents changed (rerun --write)")
        for key in ("distance_m", "brake_energy_J"):
            if abs(new[key] / old[key] - 1) > CHECK_RTOL:
                bad.append(f"{name}: {key} {new[key]!r} against {old[key]!r} stored")
    print("\n".join(bad) if bad else f"all {len(cases)} references reproduced within {CHECK_RTOL:g}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    raise SystemExit(main(sys.argv[1:]))
