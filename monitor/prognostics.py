"""Prognostics that see the fault: a health-state estimator of the brake with an uncertain RUL.

The paper's RUL is Archard's: the wear metric summed from the measured pressure and wheel speed
at the *healthy* wear rate. A brake that wears faster (the paper's fault: material lost about
twice as fast) is worn out while that RUL still says 40 % of its life is left. The anomaly
detector knows something is wrong a few landings after the onset; this estimator acts on it.

Model (a NASA ProgPy :class:`progpy.PrognosticsModel`, :class:`BrakeWearModel`), one step per
landing:

* states: w (true wear fraction gamma/gamma_f), m (wear-rate multiplier, 1 when healthy),
  b (offset of the brake friction from its nominal law, the fault's own friction change);
* input: u, the landing's Archard increment at the healthy rate (measured P_b, omega), over gamma_f;
* next state: w + m u, m, b (random walks on m and b);
* output: the torque observer's landing mean mu_b_hat = c0 + c1 mu_law(w) + b, mu_law the nominal
  mu_b(wear) law (:meth:`brake_env.params.BrakeParams.mu_level`), c0, c1 the observer's
  calibration against it (:meth:`HealthEstimator.fit`);
* event: end of life when w >= 1.

While the detector has not flagged the brake, the estimate is Archard's (m = 1 exactly, no
filter): on a healthy brake nothing changes. At the first brake-anomaly flag ProgPy's
:class:`~progpy.state_estimators.UnscentedKalmanFilter` starts from the Archard wear, a
wear-rate multiplier drawn from the fleet's flagged brakes (learned by :meth:`fit` from their
run-to-failure records: m = wear left at the flag over the Archard wear flown after it) and the
friction offset seen in the flagged window, and fuses every later landing's Archard increment
and mu_b_hat. Landings without a usable mu_b_hat (untested, a sensor fault) are predicted only.

RUL (fraction of the life, as the paper's): 1 - w, with a 90 % interval from the filter's
posterior of w; in landings: (1 - w) / (m u_bar) with u_bar the healthy mean increment, its
interval from samples of the posterior (ProgPy's ``MultivariateNormalDist.sample``).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from brake_env.params import ModelParams

Z90 = 1.6448536269514722
"""Half-width of a two-sided 90 % normal interval, in standard deviations."""


def _progpy():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import progpy
        from progpy.state_estimators import UnscentedKalmanFilter
        from progpy.uncertain_data import MultivariateNormalDist
    return progpy, UnscentedKalmanFilter, MultivariateNormalDist


def brake_wear_model(params: dict[str, float], model: ModelParams | None = None):
    """The ProgPy model of the module docstring (built on first use: ProgPy is imported lazily)."""
    progpy, _, _ = _progpy()
    brake = (model or ModelParams()).brake

    class BrakeWearModel(progpy.PrognosticsModel):
        """Brake health per landing: states w, m, b; input u; output mu; event EOL."""

        inputs = ["u"]
        states = ["w", "m", "b"]
        outputs = ["mu"]
        events = ["EOL"]
        default_parameters = {
            "x0": {"w": 0.0, "m": 1.0, "b": 0.0},
            "process_noise": {"w": 0.0, "m": 0.0, "b": 0.0},
            "measurement_noise": {"mu": 0.0},
            "c0": params["c0"],
            "c1": params["c1"],
        }

        def next_state(self, x, u, dt):
            return self.StateContainer({"w": x["w"] + x["m"] * u["u"] * dt, "m": x["m"], "b": x["b"]})

        def output(self, x):
            mu = self.parameters["c0"] + self.parameters["c1"] * brake.mu_level(float(x["w"])) + x["b"]
            return self.OutputContainer({"mu": mu})

        def event_state(self, x):
            return {"EOL": max(0.0, 1.0 - float(x["w"]))}

        def threshold_met(self, x):
            return {"EOL": float(x["w"]) >= 1.0}

    return BrakeWearModel(process_noise=0.0, measurement_noise=0.0)


@dataclass(frozen=True)
class HealthState:
    """The estimator's view of the brake after a landing.

    Attributes:
        rul: mean RUL, fraction of the life (1 - w).
        rul_low, rul_high: its 90 % interval.
        wear_rate: the wear-rate multiplier m (1: healthy).
        rul_landings: mean RUL in landings at the healthy mean increment times m.
        rul_landings_low, rul_landings_high: its 90 % interval.
        filtering: whether the fault filter runs (after the first brake-anomaly flag).
    """

    rul: float
    rul_low: float
    rul_high: float
    wear_rate: float
    rul_landings: float
    rul_landings_low: float
    rul_landings_high: float
    filtering: bool


class HealthEstimator:
    """Health-state estimator over (wear, wear-rate multiplier, friction offset); see the module.

    Args:
        params: the calibration (default: the shipped ``monitor/data/prognostics.json``, fitted
            by ``brake fit prognostics``): ``c0``, ``c1``, ``sigma_mu`` (observer vs the
            nominal law), ``u_bar`` (healthy mean increment), ``m_prior`` and ``m_prior_std`` (the
            fleet's flagged brakes), ``lag`` (mean landings from onset to flag).
        model: the nominal model (the mu_b law).
    """

    KEYS = ("c0", "c1", "sigma_mu", "u_bar", "m_prior", "m_prior_std", "lag")

    def __init__(self, params: dict[str, float] | None = None, model: ModelParams | None = None):
        self.model = model or ModelParams()
        if params is not None:
            self.params_ = _checked(params)
        self.reset()

    # ---- calibration -------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path | None = None) -> HealthEstimator:
        if path is None:
            doc = json.loads(resources.files("monitor").joinpath("data/prognostics.json").read_text())
        else:
            from brake_env.files import read_json_file

            doc = read_json_file(path, "prognostics calibration")
        if not isinstance(doc, dict) or not isinstance(doc.get("params"), dict):
            raise ValueError("prognostics calibration: expected {'params': {...}}")
        return cls(doc["params"])

    def fit(self, healthy: list[dict[str, Any]], faulty: list[dict[str, Any]]) -> HealthEstimator:
        """Learn the calibration from lifetime records (``brake life`` JSON records).

        ``healthy``: nominal lives: c0, c1, sigma_mu by least squares of the tested landings'
        mu_b_hat on mu_law(Archard wear), and u_bar, the mean Archard increment per landing.
        ``faulty``: run-to-failure lives of flagged brakes: per life m = (1 - w_flag) /
        (Archard wear flown after the flag), its mean and std over the lives, and the mean
        landings from the onset to the flag.
        """
        brake = self.model.brake
        x, y, incs = [], [], []
        for r in healthy:
            w = 1.0 - np.asarray(r["rul_archard"] if "rul_archard" in r else r["rul_est"], float)
            incs.append(np.diff(np.concatenate([[0.0], w])))
            for k, (mu, tested) in enumerate(zip(r["mu_b_est"], r["tested"], strict=True)):
                if tested and mu is not None and np.isfinite(mu):
                    x.append(brake.mu_level(float(w[k])))
                    y.append(float(mu))
        if len(x) < 10:
            raise ValueError("fit needs healthy lives with at least 10 tested landings")
        a = np.column_stack([np.ones(len(x)), x])
        coef, *_ = np.linalg.lstsq(a, np.asarray(y), rcond=None)
        resid = np.asarray(y) - a @ coef
        ms, lags = [], []
        for r in faulty:
            first = r.get("first_flag")
            if first is None or r.get("life_landings") is None:
                continue
            w = 1.0 - np.asarray(r["rul_archard"] if "rul_archard" in r else r["rul_est"], float)
            after = w[-1] - w[first - 1]
            if after > 0:
                ms.append((1.0 - w[first - 1]) / after)
            if r.get("onset_landing") is not None:
                lags.append(first - r["onset_landing"])
        if not ms:
            raise ValueError("fit needs run-to-failure lives of flagged brakes")
        self.params_ = _checked(
            {
                "c0": float(coef[0]),
                "c1": float(coef[1]),
                "sigma_mu": float(np.std(resid)),
                "u_bar": float(np.mean(np.concatenate(incs))),
                "m_prior": float(np.mean(ms)),
                "m_prior_std": float(max(np.std(ms), 0.05)),
                "lag": float(np.mean(lags)) if lags else 0.0,
            }
        )
        self.n_fitted_ = (len(healthy), len(ms))
        return self

    # ---- use ---------------------------------------------------------------------------
    def reset(self, wear: float = 0.0) -> None:
        """A new brake (or one of known wear fraction ``wear``): Archard mode, no filter."""
        self.w = float(wear)
        self.filter = None
        self.k = 0
        self._recent: list[tuple[float, float]] = []  # (w, mu_b_hat) of the last tested landings

    def update(self, u: float, mu: float | None, flag: bool) -> HealthState:
        """One landing: its healthy-rate Archard increment ``u`` (fraction of gamma_f), the observer's
        mu_b_hat (None or NaN if not usable) and the anomaly detector's flag."""
        if not hasattr(self, "params_"):
            raise RuntimeError("HealthEstimator: fit() or load() first")
        self.k += 1
        ok = mu is not None and np.isfinite(mu)
        if self.filter is None:
            self.w += u
            if ok:
                self._recent = [*self._recent[-4:], (self.w, float(mu))]
            if flag:
                self._start()
            return self.state()
        self._step(u, float(mu) if ok else None)
        return self.state()

    def _law(self, w: float) -> float:
        p = self.params_
        return p["c0"] + p["c1"] * self.model.brake.mu_level(w)

    def _start(self) -> None:
        """The first flag: the filter starts from Archard's wear plus what the fault wore since
        its onset (the fleet's lag at the prior multiplier), the prior multiplier and the friction
        offset of the recent landings."""
        _, ukf_cls, mvn = _progpy()
        p = self.params_
        m0, sm = p["m_prior"], p["m_prior_std"]
        extra = max(m0 - 1.0, 0.0) * p["lag"] * p["u_bar"]
        w0 = self.w + extra
        b0 = float(np.mean([mu - self._law(w) for w, mu in self._recent])) if self._recent else 0.0
        sw = max(0.5 * extra, 1e-3) + sm * p["lag"] * p["u_bar"]
        cov = np.diag([sw**2, sm**2, (2.0 * p["sigma_mu"]) ** 2])
        self._model = brake_wear_model(p, self.model)
        x0 = mvn(["w", "m", "b"], np.array([w0, m0, b0]), cov)
        q = np.diag([(0.02 * p["u_bar"]) ** 2, (0.01 * sm) ** 2 + 1e-6, (0.1 * p["sigma_mu"]) ** 2])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.filter = ukf_cls(self._model, x0, t0=0.0, dt=1.0, Q=q)
        self.filter.filter.R = np.array([[p["sigma_mu"] ** 2]])
        self._t = 0.0

    def _step(self, u: float, mu: float | None) -> None:
        f = self.filter
        self._t += 1.0
        r = f.filter.R
        if mu is None:  # predict only: an uninformative measurement at the prediction
            f.filter.R = np.array([[1e12]])
            mu = self._law(float(f.filter.x[0])) + float(f.filter.x[2])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            f.estimate(self._t, {"u": u}, {"mu": mu})
        f.filter.R = r
        x = f.filter.x
        x[1] = max(x[1], 0.5)  # a brake does not wear at less than half its healthy rate
        self.w = float(x[0])

    def state(self, samples: int = 200) -> HealthState:
        """The current estimate (mean RUL, 90 % intervals, multiplier)."""
        p = self.params_
        if self.filter is None:
            rul = min(1.0, max(0.0, 1.0 - self.w))
            n = rul / p["u_bar"]
            return HealthState(rul, rul, rul, 1.0, n, n, n, False)
        x, cov = self.filter.filter.x, self.filter.filter.P
        sw = math.sqrt(max(cov[0, 0], 0.0))
        rul = min(1.0, max(0.0, 1.0 - x[0]))
        lo, hi = min(1.0, max(0.0, 1.0 - x[0] - Z90 * sw)), min(1.0, max(0.0, 1.0 - x[0] + Z90 * sw))
        rng = np.random.default_rng(self.k)  # reproducible samples of the posterior
        xs = rng.multivariate_normal(x[:2], cov[:2, :2] + 1e-15 * np.eye(2), size=samples)
        nl = np.clip(1.0 - xs[:, 0], 0.0, 1.0) / (np.maximum(xs[:, 1], 0.5) * p["u_bar"])
        m = float(max(x[1], 0.5))
        return HealthState(
            rul, lo, hi, m, rul / (m * p["u_bar"]), float(np.quantile(nl, 0.05)), float(np.quantile(nl, 0.95)), True
        )

    def to_dict(self) -> dict[str, Any]:
        return {"params": dict(self.params_), "n_fitted": list(getattr(self, "n_fitted_", ()))}


def _checked(params: dict) -> dict[str, float]:
    missing = set(HealthEstimator.KEYS) - set(params)
    if missing:
        raise ValueError(f"prognostics calibration lacks {sorted(missing)}")
    out = {}
    for k in HealthEstimator.KEYS:
        v = params[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"prognostics calibration: {k} must be a finite number, got {v!r}")
        out[k] = float(v)
    for k in ("sigma_mu", "u_bar", "m_prior", "m_prior_std"):
        if out[k] <= 0:
            raise ValueError(f"prognostics calibration: {k} must be > 0, got {out[k]}")
    return out


# ---- prognostics metrics -----------------------------------------------------------------
def prognostics_metrics(
    rul_pred: np.ndarray, rul_true: np.ndarray, start: int, alpha: float = 0.2
) -> dict[str, float | None]:
    """Standard prognostics metrics of RUL predictions in landings from landing index ``start``
    (0-based) to the end of life: alpha-lambda accuracy (the fraction of those landings whose
    prediction is within +-alpha of the true RUL), the prognostic horizon (landings before the end
    of life from which every prediction stays within alpha of the true RUL, in the alpha bounds
    around the true RUL) and the mean relative error."""
    pred = np.asarray(rul_pred, float)[start:]
    true = np.asarray(rul_true, float)[start:]
    ok = true > 0
    pred, true = pred[ok], true[ok]
    if true.size == 0:
        return {"alpha_lambda": None, "prognostic_horizon": None, "mean_relative_error": None}
    inside = np.abs(pred - true) <= alpha * true
    ph = None
    bad = np.flatnonzero(~inside)
    first_good = 0 if bad.size == 0 else int(bad[-1]) + 1
    if first_good < true.size:
        ph = float(true[first_good])
    return {
        "alpha_lambda": float(inside.mean()),
        "prognostic_horizon": ph,
        "mean_relative_error": float(np.mean(np.abs(pred - true) / true)),
    }
