"""Deliberate 5 % errors in the parameters that define the task and the monitor.

``BRAKE_MUTATION=NAME python -m pytest`` applies one of them before the tests run (see
``tests/conftest.py``); ``python tools/mutation_check.py`` runs the suite once per mutation and
reports which tests catch it (docs/development.md). A mutation nobody catches is a claim that no
test guards.
"""

from __future__ import annotations

import dataclasses


def _scale_default(cls, field: str, factor: float | None = None, value=None) -> None:
    """Change the constructor default of a (frozen) dataclass field."""
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    defaults = list(cls.__init__.__defaults__)
    k = names.index(field) - (len(names) - len(defaults))
    defaults[k] = defaults[k] * factor if value is None else value
    cls.__init__.__defaults__ = tuple(defaults)


def _burckhardt():
    from brake_env.params import RUNWAYS

    r = next(r for r in RUNWAYS if r.name == "dry_asphalt")
    object.__setattr__(r, "th2", r.th2 * 1.05)  # shared by every scenario on that runway


def _natural_frequency():
    from brake_env.params import ActuatorParams

    _scale_default(ActuatorParams, "natural_frequency", 1.05)


def _delay():
    from brake_env.params import ActuatorParams

    # 5 % of 10 ms (10.5 ms) rounds to the same 10 physics steps of 1 ms: the smallest change the
    # discrete model can represent is one step (+10 %)
    _scale_default(ActuatorParams, "delay", value=0.011)


def _pressure_noise():
    from brake_env.params import SensorParams

    _scale_default(SensorParams, "pressure_noise", 1.05)


def _lock_penalty():
    from brake_env.params import SimulationParams

    _scale_default(SimulationParams, "lock_penalty", 1.05)


def _gamma_f():
    from brake_env.wear import calibration

    calibration()["gamma_f"] *= 1.05


def _fault_multiplier():
    from brake_env.wear import calibration

    calibration()["faulty"]["wear_multiplier"] *= 1.05


def _gmm_sigma():
    import numpy as np

    from monitor.gmm import NominalWearModel

    load = NominalWearModel.load.__func__

    def mutated(cls, path=None):
        m = load(cls, path)
        cov = m.covariances.copy()
        for k in range(cov.shape[0]):
            cond_var = cov[k, 1, 1] - cov[k, 0, 1] ** 2 / cov[k, 0, 0]
            cov[k, 1, 1] += (1.05**2 - 1.0) * cond_var  # conditional sigma x 1.05, regression unchanged
        return NominalWearModel(m.weights, m.means, cov, m.meta)

    NominalWearModel.load = classmethod(mutated)
    assert np.isfinite(NominalWearModel.load().conditional_sigmas()).all()


def _alpha():
    from monitor.detector import DetectorParams

    _scale_default(DetectorParams, "alpha", 1.05)


MUTATIONS = {
    "burckhardt_th2_dry_asphalt": ("Burckhardt th2 of dry asphalt x 1.05", _burckhardt),
    "actuator_natural_frequency": ("actuator natural frequency x 1.05", _natural_frequency),
    "transport_delay": ("transport delay 10 -> 11 ms (one physics step; 5 % is not representable)", _delay),
    "pressure_sensor_noise": ("pressure sensor noise x 1.05", _pressure_noise),
    "lock_penalty": ("lock penalty x 1.05", _lock_penalty),
    "gamma_f": ("end-of-life threshold gamma_f x 1.05", _gamma_f),
    "fault_wear_multiplier": ("faulty profile's wear multiplier x 1.05", _fault_multiplier),
    "gmm_conditional_sigma": ("GMM conditional sigma of mu_b x 1.05", _gmm_sigma),
    "z_test_alpha": ("Z-test significance alpha x 1.05", _alpha),
}


def apply_mutation(name: str) -> None:
    if name not in MUTATIONS:
        raise ValueError(f"unknown mutation {name!r}; expected one of {sorted(MUTATIONS)}")
    MUTATIONS[name][1]()
