"""Anomaly detection (paper 3.3): sliding window, clustering, conditional density, Z-test.

After every landing the pair (c_e_hat, mu_b_hat) enters a window of the last N
pairs (eq. 12). Each pair goes to the GMM component of highest (unweighted)
log-likelihood (eq. 13), the window to the majority vote (eq. 14; a tie goes
to the tied component with the largest summed log-likelihood over the window).
The window's mean c_e (eq. 15) gives the conditional 1-D Gaussian of mu_b of
the voted component (eq. 16), and the window mean of mu_b is Z-tested against it.

Z statistic: the standard statistic of the mean of N samples,
Z = (x_bar - mu_bar) / (sigma_bar / sqrt(N)). The paper prints
Z = (x_bar - mu_bar) / (sigma_bar sqrt(N)), which is smaller by a factor N and
would not be standard normal under the null hypothesis.

Significance alpha = 1e-5 (paper: 0.001 %); two-sided by default
(|Z| > z_{1 - alpha/2} = 4.417), or one-sided ``"less"`` (Z < -z_{1 - alpha}
= -4.265: only a friction *loss* is flagged). Negative Z: mu_b below the
nominal expectation. The window N comes from :func:`window_size` (power
analysis) unless given. Until N pairs have arrived no test is made (Z = NaN,
no flag).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import stats

from brake_env.params import check_number

from .gmm import NominalWearModel

ALTERNATIVES = ("two-sided", "less")


def z_critical(alpha: float, alternative: str = "two-sided") -> float:
    """Critical |Z| of a Z-test at level alpha."""
    _check_alpha_alt(alpha, alternative)
    return float(stats.norm.isf(alpha / 2 if alternative == "two-sided" else alpha))


def z_test_power(n: int, sigma: float, distance: float, alpha: float, alternative: str = "two-sided") -> float:
    """Power of the Z-test of the mean of n samples (std sigma) against a shift ``distance``."""
    _check_alpha_alt(alpha, alternative)
    if not (sigma > 0 and distance > 0 and n >= 1):
        raise ValueError("sigma and distance must be > 0 and n >= 1")
    zc = z_critical(alpha, alternative)
    shift = distance * np.sqrt(n) / sigma
    if alternative == "two-sided":
        return float(stats.norm.sf(zc - shift) + stats.norm.cdf(-zc - shift))
    return float(stats.norm.sf(zc - shift))


def window_size(
    sigma: float,
    distance: float = 0.051,
    alpha: float = 1e-5,
    power: float = 0.99,
    alternative: str = "two-sided",
    n_max: int = 10000,
) -> int:
    """Smallest window N whose Z-test reaches ``power`` for a mean shift ``distance`` (paper 3.3).

    ``sigma`` is the std of one mu_b sample under the null (the conditional sigma
    of the nominal GMM). Paper: power 0.99, distance 0.051, alpha 1e-5 -> N = 3.
    """
    if not (np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma must be finite and > 0, got {sigma!r}")
    if not (np.isfinite(distance) and distance > 0):
        raise ValueError(f"distance must be finite and > 0, got {distance!r}")
    if not (0 < power < 1):
        raise ValueError(f"power must be in (0, 1), got {power!r}")
    for n in range(1, n_max + 1):
        if z_test_power(n, sigma, distance, alpha, alternative) >= power:
            return n
    raise ValueError(f"no window up to {n_max} reaches power {power}")


def _check_alpha_alt(alpha: float, alternative: str) -> None:
    if not (0 < alpha < 1):
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if alternative not in ALTERNATIVES:
        raise ValueError(f"alternative must be one of {ALTERNATIVES}, got {alternative!r}")


@dataclass(frozen=True)
class DetectorParams:
    """Settings of the consistency check.

    Attributes:
        alpha: significance level *(paper: 0.001 %)*.
        alternative: ``"two-sided"`` (default) or ``"less"``.
        power: power required by the window-size analysis *(paper: 99 %)*.
        distance: detectable distance in mean mu_b *(paper: 0.051)*.
        window: window length N; ``None`` computes it with :func:`window_size`
            from the largest conditional sigma of the fitted components.
    """

    alpha: float = 1e-5
    alternative: str = "two-sided"
    power: float = 0.99
    distance: float = 0.051
    window: int | None = None

    def __post_init__(self) -> None:
        check_number(self, "alpha", 0, 1, lo_open=True, hi_open=True)
        check_number(self, "power", 0, 1, lo_open=True, hi_open=True)
        check_number(self, "distance", 0, 10, lo_open=True)
        _check_alpha_alt(self.alpha, self.alternative)
        if not (0 < self.power < 1):
            raise ValueError(f"power must be in (0, 1), got {self.power!r}")
        if not (np.isfinite(self.distance) and self.distance > 0):
            raise ValueError(f"distance must be finite and > 0, got {self.distance!r}")
        if self.window is not None:
            check_number(self, "window", 1, 10_000, integer=True)


@dataclass(frozen=True)
class WindowTest:
    """Outcome of one :meth:`AnomalyDetector.update`.

    Attributes:
        z: Z statistic (NaN until the window is full).
        component: voted component, 0-based (-1 until the window is full).
        flag: anomaly flag.
        c_e_mean: window mean of c_e, J.
        mu_b_mean: window mean of mu_b.
        expected_mu_b: conditional mean of mu_b given c_e_mean.
        sigma: conditional std of one mu_b sample.
        n: pairs in the window.
    """

    z: float
    component: int
    flag: bool
    c_e_mean: float
    mu_b_mean: float
    expected_mu_b: float
    sigma: float
    n: int


class AnomalyDetector:
    """Estimator-style consistency check: ``fit`` (or ``from_model``), then ``update`` after each landing."""

    def __init__(self, params: DetectorParams | None = None):
        self.params = params or DetectorParams()
        self.model_: NominalWearModel | None = None
        self.window_: int | None = None
        self._zc: float | None = None
        self._pairs: deque[tuple[float, float]] = deque()

    # ---- fitting ------------------------------------------------------------------
    def fit(self, c_e: np.ndarray, mu_b: np.ndarray, n_components: int = 4, seed: int = 0) -> AnomalyDetector:
        """Fit the nominal GMM on nominal (c_e [J], mean mu_b) pairs."""
        return self.set_model(NominalWearModel.fit(c_e, mu_b, n_components=n_components, seed=seed))

    @classmethod
    def from_model(cls, model: NominalWearModel | None = None, params: DetectorParams | None = None) -> AnomalyDetector:
        """A detector on a fitted model (``None``: the shipped model)."""
        return cls(params).set_model(model if model is not None else NominalWearModel.load())

    def set_model(self, model: NominalWearModel) -> AnomalyDetector:
        self.model_ = model
        p = self.params
        self.window_ = p.window or window_size(
            float(np.max(model.conditional_sigmas())), p.distance, p.alpha, p.power, p.alternative
        )
        self.reset()
        return self

    @property
    def z_critical(self) -> float:
        if self._zc is None:
            self._zc = z_critical(self.params.alpha, self.params.alternative)
        return self._zc

    def reset(self) -> None:
        """Empty the window (new brake)."""
        self._pairs = deque(maxlen=self.window_ or 1)

    # ---- use ----------------------------------------------------------------------
    def update(self, c_e: float, mu_b: float) -> WindowTest:
        """Add the latest landing's pair (c_e in J) and test the window."""
        if self.model_ is None:
            raise RuntimeError("call fit() or set_model() before update()")
        c_e = check_number(self, "c_e", 0.0, math.inf, value=c_e)  # a cumulative energy, J
        mu_b = check_number(self, "mu_b", 0.0, 2.0, lo_open=True, value=mu_b)  # a friction coefficient
        self._pairs.append((float(c_e), float(mu_b)))
        n = len(self._pairs)
        arr = np.array(self._pairs)
        ce_bar, mu_bar = float(arr[:, 0].mean()), float(arr[:, 1].mean())
        if n < self.window_:
            return WindowTest(float("nan"), -1, False, ce_bar, mu_bar, float("nan"), float("nan"), n)
        comp = self.vote(arr[:, 0], arr[:, 1])
        mean, sigma = self.model_.conditional(comp, ce_bar)
        z = (mu_bar - mean) / (sigma / np.sqrt(n))
        return WindowTest(float(z), comp, self.is_anomalous(z), ce_bar, mu_bar, mean, sigma, n)

    def vote(self, c_e: np.ndarray, mu_b: np.ndarray) -> int:
        """Majority vote of the per-pair maximum-log-likelihood components (eq. 13-14)."""
        ll = self.model_.component_log_likelihood(c_e, mu_b)
        g = np.argmax(ll, axis=1)
        counts = np.bincount(g, minlength=self.model_.n_components)
        tied = np.flatnonzero(counts == counts.max())
        if tied.size == 1:
            return int(tied[0])
        return int(tied[np.argmax(ll[:, tied].sum(axis=0))])

    def is_anomalous(self, z: float) -> bool:
        """The Z-test decision at the configured level and alternative."""
        zc = self.z_critical
        return bool(abs(z) > zc) if self.params.alternative == "two-sided" else bool(z < -zc)


# ---- the sequential detector: a one-sided CUSUM on the per-landing friction residual -------------
SEQUENTIAL_FORMAT = "aircraft-brake-gym/sequential-detector"
NULL_LIVES, NULL_LANDINGS, NULL_SEED = 4000, 5000, 0
"""The Monte Carlo of the CUSUM under the null (white standard normal residuals) that sets its
threshold: lives x landings (the first 100 of each dropped: the stationary regime), its seed."""
MC_ALPHA_MIN = 1e-5
"""The smallest alpha the Monte Carlo's quantile is taken at (about 200 landings above it)."""


def cusum_threshold(alpha: float = 1e-5, drift: float = 1.0) -> float:
    """Threshold h of the one-sided CUSUM S_k = max(0, S_{k-1} - z_k - drift) whose stationary
    fraction of flagged landings (S_k > h) under white standard normal residuals z_k is ``alpha``
    (the Z-test's significance: the same false-alarm rate per landing); seeded Monte Carlo of
    :data:`NULL_LIVES` x :data:`NULL_LANDINGS` landings (deterministic). Below
    :data:`MC_ALPHA_MIN` the tail is extrapolated: P(S > h) falls as exp(-2 drift h) (the root of
    E[exp(theta (-z - drift))] = 1 for Gaussian z), so h grows by ln(MC_ALPHA_MIN / alpha) / (2 drift)."""
    if not (0 < alpha < 1):
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if not (np.isfinite(drift) and drift > 0):
        raise ValueError(f"drift must be finite and > 0, got {drift!r}")
    if alpha < MC_ALPHA_MIN:
        return _cusum_quantile(MC_ALPHA_MIN, float(drift)) + math.log(MC_ALPHA_MIN / alpha) / (2.0 * drift)
    return _cusum_quantile(float(alpha), float(drift))


@lru_cache(maxsize=16)
def _cusum_quantile(alpha: float, drift: float) -> float:
    rng = np.random.default_rng(NULL_SEED)
    s = np.zeros(NULL_LIVES)
    kept = np.empty((NULL_LIVES, NULL_LANDINGS - 100))
    for t in range(NULL_LANDINGS):
        s = np.maximum(0.0, s - rng.standard_normal(NULL_LIVES) - drift)
        if t >= 100:
            kept[:, t - 100] = s
    return float(np.quantile(kept, 1.0 - alpha))


@dataclass(frozen=True)
class SequentialParams:
    """Settings of the sequential detector (:class:`SequentialDetector`), fitted by
    ``brake fit sequential`` on healthy lives (``monitor/data/sequential.json``).

    Attributes:
        bias: mean of the healthy landings' residual mu_b_hat - E[mu_b | c_e] (the GMM's).
        sigma: its std (the residual is white: one landing's observer noise).
        drift: CUSUM reference value, in sigma (1: tuned to a friction loss of 2 sigma).
        alpha: false-alarm rate per landing the threshold is set for (the Z-test's alpha).
        threshold: CUSUM threshold h, in sigma (:func:`cusum_threshold` of alpha and drift).
    """

    bias: float
    sigma: float
    drift: float = 1.0
    alpha: float = 1e-5
    threshold: float = 5.15

    def __post_init__(self) -> None:
        check_number(self, "bias", -1.0, 1.0)
        check_number(self, "sigma", 0.0, 1.0, lo_open=True)
        check_number(self, "drift", 0.0, 10.0, lo_open=True)
        check_number(self, "alpha", 0, 1, lo_open=True, hi_open=True)
        check_number(self, "threshold", 0.0, 100.0, lo_open=True)

    def to_dict(self) -> dict[str, float]:
        return {"bias": self.bias, "sigma": self.sigma, "drift": self.drift, "alpha": self.alpha,
                "threshold": self.threshold}  # fmt: skip

    @classmethod
    def load(cls, path: str | None = None) -> SequentialParams:
        """The shipped calibration (or the file ``path``); ``ValueError`` naming a bad field."""
        from importlib import resources

        from brake_env.files import read_json_file

        path = path or str(resources.files("monitor").joinpath("data/sequential.json"))
        doc = read_json_file(path, "sequential detector calibration")
        if not isinstance(doc, dict) or doc.get("format") != SEQUENTIAL_FORMAT:
            raise ValueError(f"{path}: not a sequential detector calibration (format {SEQUENTIAL_FORMAT!r})")
        p = doc.get("params")
        keys = ("bias", "sigma", "drift", "alpha", "threshold")
        if not isinstance(p, dict) or any(k not in p for k in keys):
            raise ValueError(f"{path}: params must hold {', '.join(keys)}")
        return cls(**{k: p[k] for k in keys})


@dataclass(frozen=True)
class CusumTest:
    """Outcome of one :meth:`SequentialDetector.update`.

    Attributes:
        residual: the landing's standardized residual (mu_b_hat - E[mu_b | c_e] - bias) / sigma.
        statistic: the CUSUM S_k, in sigma.
        flag: S_k above the threshold.
    """

    residual: float
    statistic: float
    flag: bool


class SequentialDetector:
    """A second brake-anomaly detector beside the paper's window Z-test: a one-sided CUSUM on
    the per-landing friction residual, standardized by the nominal model.

    The Z-test judges the mean of the last N landings: a slow friction drift (``mu_ramp``) is
    small on each of them. The CUSUM accumulates it: S_k = max(0, S_{k-1} - z_k - drift) with
    z_k = (mu_b_hat_k - E[mu_b | c_e_k] - bias) / sigma (E from the nominal GMM, bias and sigma
    from healthy lives); a flag while S_k > threshold, set for the Z-test's false-alarm rate per
    landing alpha (:func:`cusum_threshold`). Only a friction *loss* accumulates (one-sided).
    The pipeline's brake flag is either detector's.
    """

    def __init__(self, params: SequentialParams | None = None, model: NominalWearModel | None = None):
        self.params = params or SequentialParams.load()
        self.model = model if model is not None else NominalWearModel.load()
        self.reset()

    def with_alpha(self, alpha: float) -> SequentialDetector:
        """This detector with its threshold set for another false-alarm rate per landing."""
        from dataclasses import replace

        if alpha == self.params.alpha:
            return self
        h = cusum_threshold(alpha, self.params.drift)
        return SequentialDetector(replace(self.params, alpha=float(alpha), threshold=h), self.model)

    def reset(self) -> None:
        """A new brake: S = 0."""
        self.statistic = 0.0

    def update(self, c_e: float, mu_b: float) -> CusumTest:
        """Add the latest landing's pair (c_e in J, its mean mu_b_hat) and test."""
        c_e = check_number(self, "c_e", 0.0, math.inf, value=c_e)
        mu_b = check_number(self, "mu_b", 0.0, 2.0, lo_open=True, value=mu_b)
        p = self.params
        z = (mu_b - self.model.expected_mu_b(c_e) - p.bias) / p.sigma
        self.statistic = max(0.0, self.statistic - z - p.drift)
        return CusumTest(float(z), float(self.statistic), bool(self.statistic > p.threshold))
