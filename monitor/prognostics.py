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

That filter is the ``wear`` hypothesis of a bank (:mod:`monitor.hypotheses`) that also weighs
a false alarm and the friction-only faults (step, ramp, intermittent) on each landing's friction
residual, IMM style; under the friction hypotheses the wear is Archard's (a friction change
with unchanged wear does not shorten the life), with std ``archard_std`` sqrt(landings).

RUL (fraction of the life, as the paper's): the mixture p_wear (1 - w_UKF) + (1 - p_wear)
(1 - w_Archard), its 90 % interval the mixture's 5 and 95 % quantiles; in landings: the same over
the recent Archard increment per landing (an exponential average over ``U_SPAN`` landings; the
filter's over m times it), its interval from samples of the posterior.
"""

from __future__ import annotations

import functools
import json
import math
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from brake_env.params import ModelParams

from .hypotheses import HISTORY, HypothesisBank

U_SPAN = 30.0
"""Landings of the exponential average of the Archard increment that converts an RUL fraction
into landings after the first flag (a friction change changes the pressure, and the wear, per
landing)."""
Z90 = 1.6448536269514722
"""Half-width of a two-sided 90 % normal interval, in standard deviations."""


@functools.lru_cache(maxsize=1)
def _progpy():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import progpy
        from progpy.state_estimators import UnscentedKalmanFilter
        from progpy.uncertain_data import MultivariateNormalDist

    class BrakeUKF(UnscentedKalmanFilter):
        """ProgPy's unscented Kalman filter on :func:`brake_wear_model`, its sigma points moved
        through the model's own arithmetic (:func:`_wear_step`, :func:`_friction_out`) on
        their arrays: ProgPy's generic path wraps each sigma point in state containers and
        rewrites the model's noise parameters around every call (about 0.1 ms per point here).
        The same operations on the same values: the estimates are bit for bit ProgPy's
        (``tests/test_prognostics.py`` compares them)."""

        def _state_transition(self, x, dt):
            u = self._UnscentedKalmanFilter__input["u"]
            return np.array([_wear_step(x[0], x[1], u, dt), x[1], x[2]])

        def _measure(self, x):
            p = self.model.parameters
            return np.array([_friction_out(p["c0"], p["c1"], self.model.brake, x[0], x[2])])

    return progpy, BrakeUKF, MultivariateNormalDist


def _wear_step(w, m, u, dt):
    """The wear state after a landing: w + m u dt (the model's next state of w)."""
    return w + m * u * dt


def _friction_out(c0, c1, brake, w, b):
    """The model's output: the landing mean mu_b_hat of a brake of wear w and friction offset b."""
    return c0 + c1 * brake.mu_level(float(w)) + b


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
            return self.StateContainer({"w": _wear_step(x["w"], x["m"], u["u"], dt), "m": x["m"], "b": x["b"]})

        def output(self, x):
            mu = _friction_out(self.parameters["c0"], self.parameters["c1"], brake, x["w"], x["b"])
            return self.OutputContainer({"mu": mu})

        def event_state(self, x):
            return {"EOL": max(0.0, 1.0 - float(x["w"]))}

        def threshold_met(self, x):
            return {"EOL": float(x["w"]) >= 1.0}

    m = BrakeWearModel(process_noise=0.0, measurement_noise=0.0)
    m.brake = brake  # (the output's friction law, for the filter's array path)
    return m


@dataclass(frozen=True)
class HealthState:
    """The estimator's view of the brake after a landing.

    Attributes:
        rul: mean RUL, fraction of the life (1 - w).
        rul_low, rul_high: its 90 % interval.
        wear_rate: the wear-rate multiplier m (1: healthy).
        rul_landings: mean RUL in landings: at the healthy mean increment before the first flag,
            then at the recent Archard increment (times m under ``wear``).
        rul_landings_low, rul_landings_high: its 90 % interval.
        filtering: whether the fault filter runs (after the first brake-anomaly flag).
        hypothesis: the most probable brake hypothesis (:mod:`monitor.hypotheses`; ``nominal``
            before the first flag).
        hypothesis_prob: its probability (1 before the first flag).
        p_wear: the probability that the wear rate changed (the weight of the filter's RUL).
    """

    rul: float
    rul_low: float
    rul_high: float
    wear_rate: float
    rul_landings: float
    rul_landings_low: float
    rul_landings_high: float
    filtering: bool
    hypothesis: str = "nominal"
    hypothesis_prob: float = 1.0
    p_wear: float = 0.0


class HealthEstimator:
    """Health-state estimator over (wear, wear-rate multiplier, friction offset); see the module.

    Args:
        params: the calibration (default: the shipped ``monitor/data/prognostics.json``, fitted
            by ``brake fit prognostics``): ``c0``, ``c1``, ``sigma_mu`` (observer vs the
            nominal law), ``u_bar`` (healthy mean increment), ``m_prior`` and ``m_prior_std`` (the
            fleet's flagged brakes), ``lag`` (mean landings flown faulty by the first flag, the
            onset and the flag included), ``wear_drop`` and ``wear_drop_max`` (the flagged brakes'
            friction signature after the onset: a fall per landing and its most, the ``wear``
            hypothesis of :mod:`monitor.hypotheses`), ``archard_std`` (std of Archard's wear
            against the true wear per square root of a landing: the friction hypotheses' interval).
        model: the nominal model (the mu_b law).
    """

    KEYS = (
        "c0",
        "c1",
        "sigma_mu",
        "u_bar",
        "m_prior",
        "m_prior_std",
        "lag",
        "wear_drop",
        "wear_drop_max",
        "archard_std",
    )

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
        est = cls(doc["params"])
        if doc.get("runway") is not None:
            est.runway_ = _checked_runway(doc["runway"])
        return est

    def fit(self, healthy: list[dict[str, Any]], faulty: list[dict[str, Any]]) -> HealthEstimator:
        """Learn the calibration from lifetime records (``brake life`` JSON records).

        ``healthy``: nominal lives: c0, c1, sigma_mu by least squares of the tested landings'
        mu_b_hat on mu_law(Archard wear), u_bar, the mean Archard increment per landing, and
        archard_std: the std per square root of a landing whose 90 % band holds every healthy
        landing's |Archard wear - true wear| (the largest |error| / sqrt(landing), over 1.645).
        ``faulty``: run-to-failure lives of flagged brakes: per life m = (1 - w_flag) /
        (Archard wear flown after the flag), its mean and std over the lives, the mean landings
        flown faulty by the flag (``onset_landing``: the first faulty landing, 1-based), and the
        friction signature after the onset: the mean residual n landings after it fitted as
        -min(wear_drop n, wear_drop_max) over the first 30.
        """
        brake = self.model.brake
        x, y, incs, errs = [], [], [], []
        for r in healthy:
            w = 1.0 - np.asarray(r["rul_archard"] if "rul_archard" in r else r["rul_est"], float)
            incs.append(np.diff(np.concatenate([[0.0], w])))
            if "rul_true" in r:
                e = w - (1.0 - np.asarray(r["rul_true"], float))
                errs.append(np.abs(e) / np.sqrt(np.arange(1, len(e) + 1)))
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
        after: list[list[float]] = [[] for _ in range(30)]
        for r in faulty:
            first = r.get("first_flag")
            if first is None or r.get("life_landings") is None:
                continue
            w = 1.0 - np.asarray(r["rul_archard"] if "rul_archard" in r else r["rul_est"], float)
            flown = w[-1] - w[first - 1]
            if flown > 0:
                ms.append((1.0 - w[first - 1]) / flown)
            onset = r.get("onset_landing")
            if onset is not None:
                lags.append(first - onset + 1)
                for n in range(30):
                    k = onset - 1 + n
                    mu = r["mu_b_est"][k] if k < len(w) else None
                    if mu is not None and r["tested"][k] and np.isfinite(mu):
                        after[n].append(float(mu) - (coef[0] + coef[1] * brake.mu_level(float(w[k]))))
        if not ms:
            raise ValueError("fit needs run-to-failure lives of flagged brakes")
        self.runway_ = _fit_runway(healthy)
        drop, drop_max = _signature([float(np.mean(v)) if v else float("nan") for v in after])
        self.params_ = _checked(
            {
                "c0": float(coef[0]),
                "c1": float(coef[1]),
                "sigma_mu": float(np.std(resid)),
                "u_bar": float(np.mean(np.concatenate(incs))),
                "m_prior": float(np.mean(ms)),
                "m_prior_std": float(max(np.std(ms), 0.05)),
                "lag": float(np.mean(lags)) if lags else 0.0,
                "wear_drop": drop,
                "wear_drop_max": drop_max,
                "archard_std": float(np.max(np.concatenate(errs)) / Z90) if errs else 1e-6,
            }
        )
        self.n_fitted_ = (len(healthy), len(ms))
        return self

    # ---- use ---------------------------------------------------------------------------
    def reset(self, wear: float = 0.0) -> None:
        """A new brake (or one of known wear fraction ``wear``): Archard mode, no filter."""
        self.w = float(wear)
        self.wa = float(wear)  # Archard's wear (the friction hypotheses' estimate)
        self.filter = None
        self.bank: HypothesisBank | None = None
        self.k = 0
        self.u_hat = None  # the recent Archard increment per landing (EWMA, U_SPAN landings)
        # (landing, residual, Archard's wear before and after it) of the last tested landings
        self._recent: list[tuple[int, float, float, float]] = []

    def update(self, u: float, mu: float | None, flag: bool) -> HealthState:
        """One landing: its healthy-rate Archard increment ``u`` (fraction of gamma_f), the observer's
        mu_b_hat (None or NaN if not usable) and the anomaly detector's flag."""
        if not hasattr(self, "params_"):
            raise RuntimeError("HealthEstimator: fit() or load() first")
        self.k += 1
        ok = mu is not None and np.isfinite(mu)
        before = self.wa
        self.wa += u
        self.u_hat = self.params_["u_bar"] if self.u_hat is None else self.u_hat + (u - self.u_hat) / U_SPAN
        r = float(mu) - self._law(self.wa) if ok else None
        if self.filter is None:
            self.w = self.wa
            if r is not None:
                self._recent = [*self._recent[-(HISTORY - 1) :], (self.k, r, before, self.wa)]
            if flag:
                self._start()
            return self.state()
        self._step(u, float(mu) if ok else None)
        if r is not None:
            self.bank.update(self.k, r)
        return self.state()

    def _law(self, w: float) -> float:
        p = self.params_
        return p["c0"] + p["c1"] * self.model.brake.mu_level(w)

    def _law_term(self, tau: int, k: int) -> float:
        """The ``wear`` hypothesis' wear-law term at landing k for an onset at tau: the law at the
        fleet's faster wear (Archard's at tau plus m_prior times what Archard wore since) minus
        the law at Archard's wear (:mod:`monitor.hypotheses`)."""
        w0 = self._w_before[tau]
        wk = self._w_hist.get(k, self.wa)  # (a landing of the flagged history, or this one)
        return self._law(w0 + self.params_["m_prior"] * (wk - w0)) - self._law(wk)

    def _start(self) -> None:
        """The first flag: the hypothesis bank starts on the recent residuals; the wear filter
        starts from Archard's wear plus what the fault wore since its onset (the fleet's lag at
        the prior multiplier), the prior multiplier and the friction offset of the recent landings."""
        _, ukf_cls, mvn = _progpy()
        p = self.params_
        self._w_before = {k: wb for k, _, wb, _ in self._recent}
        self._w_hist = {k: wk for k, _, _, wk in self._recent}
        history = [(k, r) for k, r, _, _ in self._recent]
        self.bank = HypothesisBank(p["sigma_mu"], p["wear_drop"], p["wear_drop_max"], history, self._law_term)
        m0, sm = p["m_prior"], p["m_prior_std"]
        extra = max(m0 - 1.0, 0.0) * p["lag"] * p["u_bar"]
        w0 = self.w + extra
        recent = self._recent[-5:]
        b0 = float(np.mean([x[1] for x in recent])) if recent else 0.0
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
        """The current estimate: before the first flag Archard's; after it the mixture over the
        hypotheses of the wear filter's RUL (weight p_wear) and Archard's with its calibrated
        uncertainty (the friction hypotheses): mean, 90 % intervals (the mixture's 5 and 95 %
        quantiles), multiplier, the most probable hypothesis."""
        p = self.params_
        rul_a = min(1.0, max(0.0, 1.0 - self.wa))
        if self.filter is None:
            n = rul_a / p["u_bar"]
            return HealthState(rul_a, rul_a, rul_a, 1.0, n, n, n, False)
        x, cov = self.filter.filter.x, self.filter.filter.P
        pw = self.bank.p_wear()
        sw = math.sqrt(max(cov[0, 0], 0.0))
        sa = max(p["archard_std"] * math.sqrt(self.k), 1e-9)
        rul_w = 1.0 - float(x[0])
        comps = [(pw, rul_w, max(sw, 1e-9)), (1.0 - pw, 1.0 - self.wa, sa)]
        rul = min(1.0, max(0.0, pw * rul_w + (1.0 - pw) * (1.0 - self.wa)))
        lo, hi = (min(1.0, max(0.0, _mixture_quantile(comps, q))) for q in (0.05, 0.95))
        rng = np.random.default_rng(self.k)  # reproducible samples of the posterior
        xs = rng.multivariate_normal(x[:2], cov[:2, :2] + 1e-15 * np.eye(2), size=samples)
        u = max(self.u_hat, 1e-9)
        nl_w = np.clip(1.0 - xs[:, 0], 0.0, 1.0) / (np.maximum(xs[:, 1], 0.5) * u)
        nl_a = np.clip(1.0 - self.wa + sa * rng.standard_normal(samples), 0.0, 1.0) / u
        m = float(max(x[1], 0.5))
        n_mean = pw * min(1.0, max(0.0, rul_w)) / (m * u) + (1.0 - pw) * rul_a / u
        vals = np.concatenate([nl_w, nl_a])
        wts = np.concatenate([np.full(samples, pw), np.full(samples, 1.0 - pw)])
        n_lo, n_hi = (_weighted_quantile(vals, wts, q) for q in (0.05, 0.95))
        best, prob = self.bank.best()
        return HealthState(rul, lo, hi, pw * m + (1.0 - pw), n_mean, n_lo, n_hi, True, best, prob, pw)

    def runway_anomaly(self, scenario: str, mu_x: float) -> bool:
        """Whether a landing's tire-runway friction estimate ``mu_x`` is beyond the healthy
        landings' on its scenario (``config/runway``): |mu_x - mean| > ``z`` std (False for a
        scenario the calibration lacks, or a NaN)."""
        rw = getattr(self, "runway_", None)
        if not rw or scenario not in rw["stats"] or not np.isfinite(mu_x):
            return False
        m, sd = rw["stats"][scenario]
        return abs(mu_x - m) > rw["z"] * sd

    def to_dict(self) -> dict[str, Any]:
        out = {"params": dict(self.params_), "n_fitted": list(getattr(self, "n_fitted_", ()))}
        if getattr(self, "runway_", None):
            out["runway"] = self.runway_
        return out


def _mixture_quantile(comps: list[tuple[float, float, float]], q: float) -> float:
    """The q-quantile of a mixture of normals ((weight, mean, std), ...) by bisection of its CDF."""
    c = np.array([x for x in comps if x[0] > 0], dtype=np.float64).reshape(-1, 3)
    if c.shape[0] == 0:
        raise ValueError("a mixture needs a component of positive weight")
    return float(_bisect_mixture(c, float(q)))


@nb.njit(cache=True)
def _bisect_mixture(c, q):
    """:func:`_mixture_quantile` on the rows (weight, mean, std) of ``c``: 60 bisections of the
    mixture's CDF between the components' 10-sigma bounds (compiled: the C library's erfc, as
    Python's ``math.erfc``)."""
    lo, hi = np.inf, -np.inf
    for k in range(c.shape[0]):
        lo = min(lo, c[k, 1] - 10.0 * c[k, 2])
        hi = max(hi, c[k, 1] + 10.0 * c[k, 2])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        cdf = 0.0
        for k in range(c.shape[0]):
            cdf += c[k, 0] * 0.5 * math.erfc((c[k, 1] - mid) / (c[k, 2] * math.sqrt(2.0)))
        if cdf < q:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _weighted_quantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    i = np.argsort(x)
    c = np.cumsum(w[i])
    return float(x[i][min(int(np.searchsorted(c, q * c[-1])), len(x) - 1)])


def _signature(mean_after: list[float]) -> tuple[float, float]:
    """(wear_drop, wear_drop_max) > 0: the least-squares fit of -min(d n, D) to the mean residual
    n = 1, 2, ... landings after the onset (NaN: no landing)."""
    r = np.asarray(mean_after, float)
    n = np.arange(1, len(r) + 1, dtype=float)
    ok = np.isfinite(r)
    if ok.sum() < 3:
        raise ValueError("fit needs the flagged brakes' landings after the onset")
    best = (math.inf, 0.0, 0.0)
    for d in np.linspace(0.001, 0.1, 199):
        for big in np.linspace(0.005, 0.3, 119):
            sse = float(np.sum((r[ok] + np.minimum(d * n[ok], big)) ** 2))
            if sse < best[0]:
                best = (sse, float(d), float(big))
    return best[1], best[2]


RUNWAY_MARGIN = 1.5
"""The runway check's threshold: this times the largest |z| of the healthy fit landings."""


def _fit_runway(healthy: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Per scenario, the mean and std of the healthy tested landings' tire-runway friction
    estimate ``mu_x`` and the threshold ``z`` (:data:`RUNWAY_MARGIN` times the largest |z| of
    those landings); None if the records lack ``mu_x``."""
    by: dict[str, list[float]] = {}
    for r in healthy:
        if "mu_x" not in r:
            return None
        for sc, mx, t in zip(r["scenario"], r["mu_x"], r["tested"], strict=True):
            if t and mx is not None and np.isfinite(mx):
                by.setdefault(sc, []).append(float(mx))
    stats = {sc: [float(np.mean(v)), float(max(np.std(v), 1e-6))] for sc, v in sorted(by.items()) if len(v) >= 5}
    if not stats:
        return None
    zs = [abs(x - stats[sc][0]) / stats[sc][1] for sc, v in by.items() if sc in stats for x in v]
    return {"stats": stats, "z": float(RUNWAY_MARGIN * max(zs))}


def _checked_runway(doc: Any) -> dict[str, Any]:
    try:
        z = float(doc["z"])
        stats = {str(k): [float(v[0]), float(v[1])] for k, v in doc["stats"].items()}
    except (KeyError, TypeError, ValueError, IndexError, AttributeError):
        raise ValueError("prognostics calibration: runway must be {'stats': {scenario: [mean, std]}, 'z': z}") from None
    if not (math.isfinite(z) and z > 0) or any(not (math.isfinite(m) and sd > 0) for m, sd in stats.values()):
        raise ValueError("prognostics calibration: runway: z and every std must be finite and > 0")
    return {"stats": stats, "z": z}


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
    for k in ("sigma_mu", "u_bar", "m_prior", "m_prior_std", "wear_drop", "wear_drop_max", "archard_std"):
        if out[k] <= 0:
            raise ValueError(f"prognostics calibration: {k} must be > 0, got {out[k]}")
    return out


# ---- prognostics metrics (NASA ProgPy's) ------------------------------------------------
QUADRATURE = 41
"""Points of the deterministic sample that stands for a report's RUL distribution."""


def rul_distribution(mean: float, low: float, high: float):
    """A report's RUL in landings (mean, 90 % interval) as ProgPy ``UnweightedSamples`` of the end
    of life: the normal with that mean and interval at its ``QUADRATURE`` quantiles (a sample
    that gives the same metrics on every run; a zero-width interval is the mean itself)."""
    from scipy.special import ndtri

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from progpy.uncertain_data import UnweightedSamples
    sd = max(high - low, 0.0) / (2.0 * Z90)
    z = ndtri((np.arange(QUADRATURE) + 0.5) / QUADRATURE)
    return UnweightedSamples([{"EOL": float(mean + sd * q)} for q in z])


def prognostics_metrics(
    rul_landings, rul_low, rul_high, start: int, alpha: float = 0.2, beta: float = 0.5
) -> dict[str, float | None]:
    """The PHM metrics of a run-to-failure life's RUL predictions in landings (the reports'
    ``rul_landings``, ``rul_landings_low``/``_high``), from landing index ``start`` (0-based) to the
    end of life, computed by ``progpy.metrics`` on the time-of-event profile (prediction time:
    the landing, 1-based; ground truth: the life's last landing):

    * ``alpha_lambda``: the fraction of prediction times at which ProgPy's alpha-lambda metric
      is met (at least ``beta`` of the distribution within +-``alpha`` of the true RUL);
    * ``prognostic_horizon``: ProgPy's PH (landings from the first prediction meeting that
      criterion to the end of life; None if none does);
    * ``relative_accuracy``: ProgPy's cumulative relative accuracy (the mean over the
      predictions of 1 - |true RUL - mean RUL| / true RUL, on the RUL distributions).

    None for all where no prediction has a true RUL > 0."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from progpy import metrics
        from progpy.predictors import ToEPredictionProfile
    mean, lo, hi = (np.asarray(a, float) for a in (rul_landings, rul_low, rul_high))
    n = mean.size
    none = {"alpha_lambda": None, "prognostic_horizon": None, "relative_accuracy": None}
    times = [t for t in range(start + 1, n) if np.isfinite(mean[t - 1])]  # (landing n: true RUL 0)
    if not times:
        return none
    toe, tte = ToEPredictionProfile(), ToEPredictionProfile()
    for t in times:
        d = rul_distribution(mean[t - 1], lo[t - 1], hi[t - 1])
        toe.add_prediction(t, d + t)
        tte.add_prediction(t, d)
    truth = {"EOL": float(n)}

    def criterion(pred, gt):  # ProgPy's TtE criterion of the horizon: alpha-bounds hold beta of it
        b = {k: [v * (1.0 - alpha), v * (1.0 + alpha)] for k, v in gt.items()}
        return {k: f >= beta for k, f in pred.percentage_in_bounds(b).items()}

    met = [metrics.alpha_lambda(toe, truth, lambda_value=t, alpha=alpha, beta=beta)["EOL"] for t in times]
    ph = metrics.prognostic_horizon(toe, criterion, truth)["EOL"]
    ra = [tte[t].relative_accuracy({"EOL": float(n - t)})["EOL"] for t in times]
    return {
        "alpha_lambda": float(np.mean(met)),
        "prognostic_horizon": None if ph is None else float(ph),
        "relative_accuracy": float(np.mean(ra)),
    }
