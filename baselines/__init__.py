"""Reference controllers: the slip-tracking PID anti-skid (paper 2.4) and action-mode wrappers."""

from .adaptive import PeakSeekingParams, PeakSeekingPolicy
from .pid import PIDParams, PIDPolicy, pid_update
from .wrappers import ResidualPIDWrapper, SlipReferenceWrapper


def __getattr__(name):
    if name == "simulate_landing":
        from .fastpath import simulate_landing

        return simulate_landing
    raise AttributeError(name)


__all__ = [
    "PeakSeekingParams",
    "PeakSeekingPolicy",
    "PIDParams",
    "PIDPolicy",
    "ResidualPIDWrapper",
    "SlipReferenceWrapper",
    "pid_update",
    "simulate_landing",
]
