"""Fault isolation among the brake hypotheses: a multiple-model bank with Markov model probabilities.

After the first brake-anomaly flag the monitor knows the brake friction left its nominal law; it
does not know why. The hypotheses (:data:`HYPOTHESES`):

* ``nominal``: a false alarm, the residual is noise;
* ``wear``: the wear rate changed (the paper's fault): the friction falls with the fleet's
  accelerated-wear signature (``d`` per landing, at most ``D``, learned from the fleet's flagged
  brakes) and then along the nominal mu_b(wear) law at the faster wear;
* ``friction_step``: a friction step b from the onset;
* ``friction_ramp``: a friction drift (a local linear trend: level b, slope s);
* ``friction_intermittent``: on each landing with probability ``p_int`` a friction change b;
* ``runway`` (per landing, not in the bank): the friction change is in the tire-runway estimate,
  not in mu_b (:mod:`monitor.pipeline` judges it before the landing enters the anomaly window).

The measurement of a landing k is the residual r_k = mu_b_hat_k - (c0 + c1 mu_law(w_k)) of the
observer's friction against the calibrated nominal law at Archard's wear w_k (noise sigma_mu). Each
hypothesis H with an onset tau (in the landings ``onset_span`` before the flag up to it) is a
linear-Gaussian model r_k = h_k(tau)' theta + l_k + e_k, theta ~ N(theta_0, P_0), with a Kalman
filter (the random walk of the ramp's slope is its process noise): its predictive density
p(r_k | r_<k, H, tau) is the likelihood of the landing. The onset is marginalised (uniform prior
over tau), and the model probabilities follow the IMM recursion

    mu_k^-(i) = sum_j T_ji mu_{k-1}(j),    mu_k(i) ∝ mu_k^-(i) p(r_k | r_<k, H_i),

with the Markov transition matrix T = (1 - eps) I + eps / (M - 1) (1 - I) (a hypothesis switches
with probability ``eps`` per landing). The hypotheses' states differ, so there is no state mixing
(each filter keeps its own), a Generalised Pseudo-Bayes bank of order 1. The intermittent model's
per-landing mixture p N(b, .) + (1 - p) N(0, .) updates b with the landing's responsibility.
The wear estimate is updated only under ``wear`` (:class:`~monitor.prognostics.HealthEstimator`):
under every friction hypothesis the wear is Archard's.
"""

from __future__ import annotations

import math

import numpy as np

HYPOTHESES = ("nominal", "wear", "friction_step", "friction_ramp", "friction_intermittent")
"""The brake hypotheses of the bank (``runway`` is judged per landing by the pipeline)."""
WEAR_HYPOTHESES = ("wear",)
"""The hypotheses under which the wear rate changed (the others leave Archard's wear)."""
FAULT_OF = {
    "accelerated_wear": "wear",
    "mu_step": "friction_step",
    "mu_ramp": "friction_ramp",
    "mu_intermittent": "friction_intermittent",
    "runway_patches": "runway",
}
"""The hypothesis that explains each fault of the fault library (``brake faults``' isolation)."""

PRIOR = {"nominal": 0.1, "wear": 0.225, "friction_step": 0.225, "friction_ramp": 0.225,
         "friction_intermittent": 0.225}  # fmt: skip
"""Model probabilities at the first flag (before the flagged window's evidence)."""
EPS = 1e-6
"""Probability per landing that the brake switches hypothesis (the transition matrix)."""
B_STD = 0.15
"""Prior std of a friction change b (mu_b units: the whole mu_b range)."""
S_STD = 0.02
"""Prior std of the ramp's slope per landing."""
S_WALK = 0.002
"""Random walk std of the ramp's slope per landing (a drift that levels off)."""
A_STD = 0.5
"""Prior std of the scale of the fleet's wear signature (mean 1)."""
P_INT = 0.3
"""Probability per landing of the intermittent change."""
ONSET_SPAN = 10
"""Onsets considered: the flag's landing and the ``ONSET_SPAN`` tested landings before it."""
HISTORY = 14
"""Tested landings before the flag kept (the onset span and a few healthy ones before it)."""


class _Filter:
    """One (hypothesis, onset) model: a Kalman filter on its parameters theta (module docstring),
    in plain floats (theta has one or two entries: the bank runs 55 of them per landing)."""

    __slots__ = ("kind", "tau", "b", "s", "pbb", "pbs", "pss", "started")

    def __init__(self, kind: str, tau: int):
        self.kind, self.tau, self.started = kind, tau, False
        self.pbs = self.pss = self.s = 0.0
        if kind == "friction_ramp":  # level b (0 until the onset) and slope s
            self.b, self.pbb, self.pss = 0.0, 0.0, S_STD**2
        elif kind == "wear":  # b: the scale of the fleet's signature
            self.b, self.pbb = 1.0, A_STD**2
        else:  # b: the friction change (step, intermittent); nominal: unused
            self.b, self.pbb = 0.0, B_STD**2

    def step(self, k: int, r: float, sig2: float, g: float, lk: float) -> float:
        """Log predictive density of residual ``r`` at tested landing ``k`` (its index in the life),
        then the update; ``g``: the wear signature, ``lk``: the wear-law term at k (both for ``wear``)."""
        if k < self.tau or self.kind == "nominal":
            return _lognorm(r, 0.0, sig2)
        if self.kind == "friction_ramp":
            if self.started:  # level += slope; the slope walks
                self.b += self.s
                self.pbb, self.pbs = self.pbb + 2.0 * self.pbs + self.pss, self.pbs + self.pss
                self.pss += S_WALK**2
            else:  # the first faulty landing: the level is one slope
                self.b, self.pbb, self.pbs = self.s, self.pss, self.pss
            self.started = True
            pred, hp = self.b, self.pbb  # h = (1, 0): h P h'
        elif self.kind == "wear":
            pred, hp = g * self.b + lk, g * g * self.pbb
        else:
            pred, hp = self.b, self.pbb
        var = hp + sig2
        if self.kind == "friction_intermittent":
            l1 = math.log(P_INT) + _lognorm(r, pred, var)
            l0 = math.log(1.0 - P_INT) + _lognorm(r, 0.0, sig2)
            top = max(l0, l1)
            ll = top + math.log(math.exp(l0 - top) + math.exp(l1 - top))
            gamma = math.exp(l1 - ll)  # the landing's responsibility of the change
            if gamma < 1e-9:
                return ll
            var = hp + sig2 / gamma
        else:
            ll = _lognorm(r, pred, var)
        e = r - pred
        if self.kind == "friction_ramp":
            kb, ks = self.pbb / var, self.pbs / var
            self.b += kb * e
            self.s += ks * e
            self.pbb, self.pbs, self.pss = self.pbb - kb * self.pbb, self.pbs - kb * self.pbs, self.pss - ks * self.pbs
        else:
            h = g if self.kind == "wear" else 1.0
            kb = self.pbb * h / var
            self.b += kb * e
            self.pbb -= kb * h * self.pbb
        return ll


def _lognorm(x: float, m: float, v: float) -> float:
    return -0.5 * (math.log(2.0 * math.pi * v) + (x - m) ** 2 / v)


class HypothesisBank:
    """The bank of the module docstring over the tested landings from the first brake flag.

    Args:
        sigma: std of one landing's residual (the calibration's ``sigma_mu``).
        d, big_d: the fleet's accelerated-wear signature: the friction falls ``d`` per landing
            after the onset, at most ``big_d`` (mu_b units, > 0).
        history: (landing index, residual) of the tested landings before the flag, oldest first,
            the flag's own landing last (its onset candidates are the last ``ONSET_SPAN`` + 1).
        law_term: ``f(tau, k)``: the wear-law term l_k of the ``wear`` hypothesis with onset tau
            (how far the law at the faster wear is below the law at Archard's wear), or None (0).
    """

    def __init__(self, sigma: float, d: float, big_d: float, history: list[tuple[int, float]], law_term=None):
        self.sig2 = float(sigma) ** 2
        self.d, self.big_d = float(d), float(big_d)
        self.law_term = law_term
        onsets = [k for k, _ in history[-(ONSET_SPAN + 1) :]]
        self.filters = {h: [_Filter(h, tau) for tau in onsets] for h in HYPOTHESES}
        self.log_w = {h: np.full(len(onsets), -math.log(len(onsets))) for h in HYPOTHESES}  # onset posterior
        self.prob = np.array([PRIOR[h] for h in HYPOTHESES], float)
        for k, r in history:
            self.update(k, r, transition=False)

    def _signature(self, k: int, tau: int) -> float:
        return -min(self.d * (k - tau + 1), self.big_d)

    def update(self, k: int, r: float, transition: bool = True) -> None:
        """The tested landing ``k`` (index in the life) with residual ``r``."""
        m = len(HYPOTHESES)
        if transition:
            t = np.full((m, m), EPS / (m - 1))
            np.fill_diagonal(t, 1.0 - EPS)
            self.prob = t.T @ self.prob
        logl = np.empty(m)
        for i, h in enumerate(HYPOTHESES):
            lls = np.array([
                f.step(k, r, self.sig2, self._signature(k, f.tau),
                       self.law_term(f.tau, k) if (h == "wear" and self.law_term and k >= f.tau) else 0.0)
                for f in self.filters[h]
            ])  # fmt: skip
            joint = self.log_w[h] + lls
            top = float(np.max(joint))
            logl[i] = top + math.log(float(np.sum(np.exp(joint - top))))
            self.log_w[h] = joint - logl[i]
        top = float(np.max(logl))
        p = self.prob * np.exp(logl - top)
        self.prob = p / p.sum()

    def probabilities(self) -> dict[str, float]:
        return {h: float(p) for h, p in zip(HYPOTHESES, self.prob, strict=True)}

    def best(self) -> tuple[str, float]:
        """The most probable hypothesis and its probability."""
        i = int(np.argmax(self.prob))
        return HYPOTHESES[i], float(self.prob[i])

    def p_wear(self) -> float:
        return float(sum(p for h, p in zip(HYPOTHESES, self.prob, strict=True) if h in WEAR_HYPOTHESES))

    def onset(self, hypothesis: str = "wear") -> int:
        """The most probable onset (landing index) under ``hypothesis``."""
        return self.filters[hypothesis][int(np.argmax(self.log_w[hypothesis]))].tau
