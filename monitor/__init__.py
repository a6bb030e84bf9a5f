"""Health and usage monitoring of the brake (paper section 3): RUL, torque observer, GMM, anomaly detection."""

from .detector import (
    AnomalyDetector,
    CusumTest,
    DetectorParams,
    SequentialDetector,
    SequentialParams,
    WindowTest,
    window_size,
    z_critical,
    z_test_power,
)
from .gmm import NominalWearModel
from .observer import ObserverParams, TorqueEstimate, TorqueObserver, VehicleConstants, design_gain
from .pipeline import HUMSPipeline, LandingReport, MissingCurrentWarning, SensorTrace
from .rul import rul_from_gamma

__all__ = [
    "AnomalyDetector",
    "CusumTest",
    "DetectorParams",
    "HUMSPipeline",
    "LandingReport",
    "MissingCurrentWarning",
    "NominalWearModel",
    "ObserverParams",
    "SensorTrace",
    "SequentialDetector",
    "SequentialParams",
    "TorqueEstimate",
    "TorqueObserver",
    "VehicleConstants",
    "WindowTest",
    "design_gain",
    "rul_from_gamma",
    "z_test_power",
    "window_size",
    "z_critical",
]


def __getattr__(name):
    if name == "HUMSWrapper":
        from .wrappers import HUMSWrapper

        return HUMSWrapper
    raise AttributeError(name)
