"""Scenario distributions for training and the named train/test splits (no Gymnasium).

The paper's 32 fixed scenarios (4 configurations x 8 runways) are the **test set**. A
:class:`ScenarioSplit` says what an agent trains on instead:

* ``"paper32"``: the 32 scenarios themselves, drawn uniformly (what v0 does: training and
  test differ only in sensor noise and mu_b scatter);
* ``"v1"`` (the default of ``AircraftBrake-v1``): the randomized :class:`ScenarioDistribution`
  below, every family in it;
* ``"v1-unseen-runways"``: the same with the wet-cobblestone and snow families held out;
* ``"v1-unseen-heavy"``: the same with the heavy configuration held out;
* ``"v1-mass-ends"``: ``"v1"`` with the mass drawn towards both ends of its range
  (``mass_shape="ends"``, below), for agents that fail at the heaviest or lightest aircraft;
* any ``ScenarioSplit(name, holdout=(...))`` of your own: runway families and/or
  configuration names kept out of training.

The randomized distribution (drawn from the env's ``np_random`` in this order):

1. **runway family** f, with probability proportional to ``time_share[f] / T_f``, T_f the
   family's mean landing time under the PID (calibrated, ``data/task.json``): by default
   every family gets the same share of the training *steps* (``weighting="time"``; an ice
   landing lasts ~125 s, a dry one ~7 s, so uniform episodes would give ice most of the
   steps); ``weighting="episode"`` draws families uniformly by episode;
2. **friction curve** between f's Burckhardt set and its neighbour's n(f) (the next family
   down in peak friction that is not held out; the lowest family pairs with the next one up):
   u ~ U(0, 0.5), th1 and th3 interpolated linearly, th2 geometrically, so every training
   runway lies strictly between two of the paper's sets and none equals a test runway;
3. **aircraft mass** m ~ U over the Table 1 range [2800, 4450] kg without the held-out
   configurations' bands (bands split at the midpoints between the Table 1 masses); the
   touchdown speed follows the mass (piecewise linear through Table 1) and the payload class
   (the mu_b speed shape) is that of the band. ``mass_shape="ends"`` maps the same uniform draw
   q to (1 - cos(pi q)) / 2 along the range (the arcsine law: the lightest and the heaviest 10 %
   of the range each get 20.5 % of the landings instead of 10 %).

A drawn scenario is named ``"m3412/snow~0.231ice"``: mass 3412 kg on a runway 0.231 of the way
from snow to ice. Its ``runway.name`` before ``~`` is its family.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .params import CONFIGS, RUNWAYS, AircraftConfig, Runway, Scenario

FRICTION_ORDER = (
    "dry_asphalt",
    "dry_concrete",
    "dry_cobblestone",
    "wet_asphalt",
    "wet_concrete",
    "wet_cobblestone",
    "snow",
    "ice",
)
"""The runway families by decreasing peak friction (1.17 ... 0.05)."""

FAMILY_NAMES = tuple(r.name for r in RUNWAYS)
CONFIG_NAMES = tuple(c.name for c in CONFIGS)
MASS_SHAPES = ("uniform", "ends")
"""How :class:`ScenarioDistribution` spreads the aircraft mass over its range."""
INTERPOLATION_MAX = 0.5
"""Upper end of u: a training runway is at most half-way from its family's set to the neighbour's."""


def family_of(runway_name: str) -> str:
    """The runway family of a (possibly randomized) runway name."""
    return runway_name.split("~", 1)[0]


def _runway(name: str) -> Runway:
    return RUNWAYS[FAMILY_NAMES.index(name)]


@dataclass(frozen=True)
class ScenarioDistribution:
    """The randomized training scenarios (see the module docstring).

    Attributes:
        families: runway families drawn.
        configs: configurations whose mass bands are drawn.
        weighting: ``"time"`` (equal share of control steps per family) or ``"episode"``.
        time_share: optional relative share per family (default equal), of steps or episodes.
        mass_shape: ``"uniform"`` (default) or ``"ends"`` (the arcsine law along the mass range).
    """

    families: tuple[str, ...] = FAMILY_NAMES
    configs: tuple[str, ...] = CONFIG_NAMES
    weighting: str = "time"
    time_share: tuple[tuple[str, float], ...] = ()
    mass_shape: str = "uniform"
    _probs: np.ndarray | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if not self.families or not self.configs:
            raise ValueError("a scenario distribution needs at least one runway family and one configuration")
        for f in self.families:
            if f not in FAMILY_NAMES:
                raise ValueError(f"unknown runway family {f!r}; expected one of {FAMILY_NAMES}")
        for c in self.configs:
            if c not in CONFIG_NAMES:
                raise ValueError(f"unknown configuration {c!r}; expected one of {CONFIG_NAMES}")
        if self.weighting not in ("time", "episode"):
            raise ValueError(f"weighting must be 'time' or 'episode', got {self.weighting!r}")
        if self.mass_shape not in MASS_SHAPES:
            raise ValueError(f"mass_shape must be one of {MASS_SHAPES}, got {self.mass_shape!r}")
        share = dict(self.time_share)
        for f, w in share.items():
            if f not in self.families:
                raise ValueError(f"time_share names {f!r}, which is not a drawn family {self.families}")
            if not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
                raise ValueError(f"time_share[{f!r}] must be a finite number >= 0, got {w!r}")
        if not sum(float(share.get(f, 1.0)) for f in self.families) > 0:
            raise ValueError("time_share gives every family weight 0")
        object.__setattr__(self, "_probs", None)  # from the calibration at the first draw

    def _probabilities(self) -> np.ndarray:
        if self._probs is None:
            share = dict(self.time_share)
            w = np.array([float(share.get(f, 1.0)) for f in self.families])
            if self.weighting == "time":
                from .tire import tire_calibration

                t = tire_calibration()["pid_landing_time_s"]
                w = w / np.array([float(t[f]) for f in self.families])
            object.__setattr__(self, "_probs", w / w.sum())
        return self._probs

    @property
    def family_probabilities(self) -> dict[str, float]:
        """Probability of each family per episode."""
        return {f: float(p) for f, p in zip(self.families, self._probabilities(), strict=True)}

    def neighbour(self, family: str) -> str | None:
        """The family a training runway of ``family`` is interpolated towards (None if alone)."""
        chain = [f for f in FRICTION_ORDER if f in self.families]
        if len(chain) == 1:
            return None
        i = chain.index(family)
        return chain[i + 1] if i + 1 < len(chain) else chain[i - 1]

    def _mass_bands(self) -> list[tuple[float, float, AircraftConfig]]:
        masses = [c.mass for c in CONFIGS]
        edges = [masses[0]] + [0.5 * (a + b) for a, b in zip(masses[:-1], masses[1:], strict=True)] + [masses[-1]]
        return [(edges[i], edges[i + 1], c) for i, c in enumerate(CONFIGS) if c.name in self.configs]

    def draw(self, rng: np.random.Generator, family: str | None = None) -> Scenario:
        """One training scenario (four draws from ``rng``: family, u, mass band position, ...);
        with ``family``, one of that family (the family is not drawn: stratified sets such as the
        validation landings of :mod:`train.validation`)."""
        if family is None:
            fam = self.families[int(rng.choice(len(self.families), p=self._probabilities()))]
        elif family in self.families:
            fam = family
        else:
            raise ValueError(f"family {family!r} is not in this distribution's {self.families}")
        u = INTERPOLATION_MAX * float(rng.random())
        mass_u = float(rng.random())
        if self.mass_shape == "ends":
            mass_u = 0.5 * (1.0 - math.cos(math.pi * mass_u))
        base = _runway(fam)
        nb = self.neighbour(fam)
        if nb is None:
            runway = Runway(f"{fam}~{u:.3f}{fam}", base.th1, base.th2, base.th3, source="randomized (v1 training)")
        else:
            other = _runway(nb)
            runway = Runway(
                f"{fam}~{u:.3f}{nb}",
                base.th1 + u * (other.th1 - base.th1),
                base.th2 * (other.th2 / base.th2) ** u,
                base.th3 + u * (other.th3 - base.th3),
                source="randomized (v1 training)",
            )
        bands = self._mass_bands()
        total = sum(hi - lo for lo, hi, _ in bands)
        pos = mass_u * total
        for lo, hi, cfg in bands:
            if pos <= hi - lo or cfg is bands[-1][2]:
                mass = min(lo + pos, hi)
                break
            pos -= hi - lo
        speed = float(np.interp(mass, [c.mass for c in CONFIGS], [c.touchdown_speed for c in CONFIGS]))
        config = AircraftConfig(f"m{mass:.0f}", mass, speed, cfg.payload_class)
        return Scenario(-1, config, runway)


@dataclass(frozen=True)
class ScenarioSplit:
    """A named train/test split: the training distribution and the held-out families/configurations.

    Attributes:
        name: how results name it.
        holdout: runway families and/or configuration names never seen in training.
        randomized: train on the randomized :class:`ScenarioDistribution` (True) or on the
            32 fixed scenarios themselves (False, ``"paper32"``, what v0 does).
        weighting: the distribution's family weighting (``"time"`` or ``"episode"``).
        mass_shape: the distribution's mass law (``"uniform"`` or ``"ends"``).
    """

    name: str
    holdout: tuple[str, ...] = ()
    randomized: bool = True
    weighting: str = "time"
    mass_shape: str = "uniform"
    _dist: ScenarioDistribution | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a split needs a name, got {self.name!r}")
        if isinstance(self.holdout, str):
            raise ValueError(f"holdout must be a sequence of names, got the string {self.holdout!r}")
        object.__setattr__(self, "holdout", tuple(self.holdout))
        for h in self.holdout:
            if h not in FAMILY_NAMES and h not in CONFIG_NAMES:
                raise ValueError(
                    f"unknown holdout {h!r}: name runway families {FAMILY_NAMES} or configurations {CONFIG_NAMES}"
                )
        # validates: something must be left to train on
        object.__setattr__(self, "_dist", self.train_distribution())

    def train_distribution(self) -> ScenarioDistribution | None:
        """The randomized training distribution (None for a split that trains on the fixed pool)."""
        fams = tuple(f for f in FAMILY_NAMES if f not in self.holdout)
        cfgs = tuple(c for c in CONFIG_NAMES if c not in self.holdout)
        if not fams or not cfgs:
            raise ValueError(f"split {self.name!r} holds out every runway family or every configuration")
        if not self.randomized:
            return None
        return ScenarioDistribution(fams, cfgs, self.weighting, mass_shape=self.mass_shape)

    def train_pool(self) -> tuple[Scenario, ...]:
        """The fixed scenarios a non-randomized split trains on (the test scenarios not held out)."""
        return tuple(s for s in self.test_scenarios() if not self.is_held_out(s))

    def test_scenarios(self) -> tuple[Scenario, ...]:
        """The test set: the paper's 32 fixed scenarios (held-out ones included)."""
        from .params import SCENARIOS

        return SCENARIOS

    def is_held_out(self, scenario: Scenario) -> bool:
        """True if the scenario's family or configuration was kept out of training."""
        return family_of(scenario.runway.name) in self.holdout or scenario.config.name in self.holdout

    def draw(self, rng: np.random.Generator) -> Scenario:
        """One training scenario."""
        dist = self._dist
        if dist is None:
            pool = self.train_pool()
            return pool[int(rng.integers(len(pool)))]
        return dist.draw(rng)


SPLITS: dict[str, ScenarioSplit] = {
    s.name: s
    for s in (
        ScenarioSplit("paper32", randomized=False),
        ScenarioSplit("v1"),
        ScenarioSplit("v1-unseen-runways", holdout=("wet_cobblestone", "snow")),
        ScenarioSplit("v1-unseen-heavy", holdout=("heavy",)),
        ScenarioSplit("v1-mass-ends", mass_shape="ends"),
    )
}
"""The named splits (see the module docstring)."""


def get_split(key: str | ScenarioSplit) -> ScenarioSplit:
    """A split by name, or the split itself; ``ValueError`` for an unknown name."""
    if isinstance(key, ScenarioSplit):
        return key
    if isinstance(key, str) and key in SPLITS:
        return SPLITS[key]
    raise ValueError(f"unknown split {key!r}; expected one of {sorted(SPLITS)} or a ScenarioSplit")
