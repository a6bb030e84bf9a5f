"""aircraft-brake-gym: Gymnasium environment of aircraft anti-skid braking with persistent brake wear.

Importing the package registers ``brake_env/AircraftBrake-v0``.
"""

from gymnasium.envs.registration import register, registry

from .landing import BrakeCampaign
from .params import CONFIGS, RUNWAYS, SCENARIO_NAMES, SCENARIOS, ModelParams, SimulationParams, get_scenario
from .wear import BrakeState, DegradationProfile, profile

__version__ = "0.1.0"
ENV_ID = "brake_env/AircraftBrake-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="brake_env.env:AircraftBrakeEnv",
        vector_entry_point="brake_env.vector:make_vector_env",
        max_episode_steps=None,
        disable_env_checker=False,
    )


def __getattr__(name):
    if name == "AircraftBrakeEnv":
        from .env import AircraftBrakeEnv

        return AircraftBrakeEnv
    raise AttributeError(name)


__all__ = [
    "AircraftBrakeEnv",
    "BrakeCampaign",
    "BrakeState",
    "CONFIGS",
    "DegradationProfile",
    "ENV_ID",
    "ModelParams",
    "RUNWAYS",
    "SCENARIOS",
    "SCENARIO_NAMES",
    "SimulationParams",
    "get_scenario",
    "profile",
]
