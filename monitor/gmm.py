"""Nominal wear model (paper 2.3): a 4-component full-covariance GMM over (c_e, mean mu_b).

The regressors are x = [c_e, mu_b_bar]: cumulative brake energy at the end of a
landing (J) and the maneuver-mean brake friction coefficient of that landing.
:meth:`NominalWearModel.fit` wraps :class:`sklearn.mixture.GaussianMixture`
(fitted on standardized data, so that ``reg_covar`` does not inflate the tiny
mu_b variance, and mapped back to SI). The fitted parameters are kept in SI
units in a small versioned JSON file (``monitor/data/nominal_gmm.json``,
written by ``brake fit characterize``); components are ordered by their c_e mean.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from brake_env.files import atomic_write_text, read_json_file

MODEL_FORMAT = "aircraft-brake-gym/nominal-wear-gmm"
MODEL_VERSION = 1
SHIPPED_FILE = "data/nominal_gmm.json"


@dataclass(frozen=True)
class NominalWearModel:
    """GMM parameters in SI units (c_e in J, mu_b dimensionless).

    Attributes:
        weights: (M,) mixture weights, summing to 1.
        means: (M, 2) component means [c_e, mu_b].
        covariances: (M, 2, 2) full covariances.
        meta: provenance (seeds, number of pairs, command), free-form.
    """

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        w = np.asarray(self.weights, dtype=np.float64)
        mu = np.asarray(self.means, dtype=np.float64)
        cov = np.asarray(self.covariances, dtype=np.float64)
        m = w.shape[0] if w.ndim == 1 else -1
        if m < 1 or mu.shape != (m, 2) or cov.shape != (m, 2, 2):
            raise ValueError(
                f"expected weights (M,), means (M, 2), covariances (M, 2, 2); got {w.shape}, {mu.shape}, {cov.shape}"
            )
        if not (np.all(np.isfinite(w)) and np.all(w > 0) and abs(w.sum() - 1.0) < 1e-6):
            raise ValueError("weights must be positive and sum to 1")
        if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(cov))):
            raise ValueError("means and covariances must be finite")
        for k in range(m):
            c = cov[k]
            if abs(c[0, 1] - c[1, 0]) > 1e-9 * np.sqrt(abs(c[0, 0] * c[1, 1])) or c[0, 0] <= 0 or c[1, 1] <= 0:
                raise ValueError(f"covariance {k} is not symmetric positive definite")
            if np.linalg.det(c) <= 0:
                raise ValueError(f"covariance {k} is not positive definite")
        for name, a in (("weights", w), ("means", mu), ("covariances", cov)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "_inv", np.linalg.inv(cov))
        object.__setattr__(self, "_lognorm", -0.5 * np.log((2 * np.pi) ** 2 * np.linalg.det(cov)))

    @property
    def n_components(self) -> int:
        return int(self.weights.shape[0])

    # ---- fitting ------------------------------------------------------------------
    @classmethod
    def fit(
        cls, c_e: np.ndarray, mu_b: np.ndarray, n_components: int = 4, seed: int = 0, n_init: int = 5
    ) -> NominalWearModel:
        """Fit a full-covariance GMM to (c_e, mu_b) pairs (c_e in J)."""
        from sklearn.mixture import GaussianMixture

        x = np.column_stack([np.asarray(c_e, dtype=np.float64), np.asarray(mu_b, dtype=np.float64)])
        if x.ndim != 2 or x.shape[0] < 2 * n_components or not np.all(np.isfinite(x)):
            raise ValueError(f"need at least {2 * n_components} finite (c_e, mu_b) pairs, got {x.shape[0]}")
        loc = x.mean(axis=0)
        scale = x.std(axis=0)
        if np.any(scale <= 0):
            raise ValueError("c_e and mu_b must both vary to fit the GMM")
        gm = GaussianMixture(n_components, covariance_type="full", random_state=seed, n_init=n_init)
        gm.fit((x - loc) / scale)
        s = np.diag(scale)
        means = gm.means_ * scale + loc
        covs = np.array([s @ c @ s for c in gm.covariances_])
        order = np.argsort(means[:, 0])
        return cls(gm.weights_[order] / gm.weights_.sum(), means[order], covs[order], {"n_pairs": int(x.shape[0])})

    # ---- evaluation -----------------------------------------------------------------
    def component_log_likelihood(self, c_e: np.ndarray | float, mu_b: np.ndarray | float) -> np.ndarray:
        """log N(x | mean_k, cov_k) of each pair under each component (unweighted, paper eq. 13); (n, M)."""
        x = np.column_stack([np.atleast_1d(np.asarray(c_e, float)), np.atleast_1d(np.asarray(mu_b, float))])
        out = np.empty((x.shape[0], self.n_components))
        for k in range(self.n_components):
            d = x - self.means[k]
            q = np.einsum("ni,ij,nj->n", d, self._inv[k], d)
            out[:, k] = -0.5 * q + self._lognorm[k]
        return out

    def conditional(self, component: int, c_e: float) -> tuple[float, float]:
        """Mean and std of mu_b given c_e under one component (paper eq. 16)."""
        if not (0 <= component < self.n_components):
            raise ValueError(f"component must be in 0..{self.n_components - 1}, got {component}")
        m = self.means[component]
        c = self.covariances[component]
        mean = m[1] + c[0, 1] / c[0, 0] * (c_e - m[0])
        var = c[1, 1] - c[0, 1] ** 2 / c[0, 0]
        return float(mean), float(np.sqrt(var))

    def expected_mu_b(self, c_e: float) -> float:
        """E[mu_b | c_e] under the whole mixture (components weighted by w_k N(c_e; m_k, s_k))."""
        var = self.covariances[:, 0, 0]
        logw = np.log(self.weights) - 0.5 * (c_e - self.means[:, 0]) ** 2 / var - 0.5 * np.log(var)
        w = np.exp(logw - logw.max())
        cond = [self.conditional(k, c_e)[0] for k in range(self.n_components)]
        return float(np.dot(w, cond) / w.sum())

    def conditional_sigmas(self) -> np.ndarray:
        """Conditional std of mu_b given c_e of every component, (M,)."""
        return np.array([self.conditional(k, 0.0)[1] for k in range(self.n_components)])

    # ---- persistence ----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        comps = []
        for k in range(self.n_components):
            c = self.covariances[k]
            mean_c, sig_c = float(self.means[k, 0]), float(np.sqrt(c[0, 0]))
            comps.append(
                {
                    "weight": float(self.weights[k]),
                    "mean": [mean_c, float(self.means[k, 1])],
                    "covariance": [[float(c[0, 0]), float(c[0, 1])], [float(c[1, 0]), float(c[1, 1])]],
                    "readable": {
                        "c_e_mean_MJ": round(mean_c / 1e6, 3),
                        "c_e_std_MJ": round(sig_c / 1e6, 3),
                        "mu_b_mean": round(float(self.means[k, 1]), 5),
                        "mu_b_std": round(float(np.sqrt(c[1, 1])), 5),
                        "rho": round(float(c[0, 1] / np.sqrt(c[0, 0] * c[1, 1])), 4),
                        "conditional_sigma": round(self.conditional(k, 0.0)[1], 6),
                    },
                }
            )
        return {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "regressors": ["c_e [J]", "mean mu_b [-]"],
            "components": comps,
            "meta": self.meta,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NominalWearModel:
        if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
            raise ValueError(f"not a nominal wear model (format {getattr(data, 'get', lambda _: None)('format')!r})")
        if data.get("version") != MODEL_VERSION:
            raise ValueError(f"unsupported model version {data.get('version')!r} (this build reads {MODEL_VERSION})")
        try:
            comps = data["components"]
            return cls(
                np.array([c["weight"] for c in comps], float),
                np.array([c["mean"] for c in comps], float),
                np.array([c["covariance"] for c in comps], float),
                dict(data.get("meta", {})),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"corrupt nominal wear model: {exc}") from None

    def save(self, path: str | Path) -> None:
        """Write the model as JSON, atomically (a failed save leaves the old file intact)."""
        atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path | None = None) -> NominalWearModel:
        """Load a model file; ``None`` loads the shipped one."""
        data = read_json_file(shipped_model_path() if path is None else path, "nominal wear model")
        return cls.from_dict(data)


def shipped_model_path() -> Path:
    return Path(str(resources.files("monitor").joinpath(SHIPPED_FILE)))
