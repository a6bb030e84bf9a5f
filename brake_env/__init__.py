"""aircraft-brake-gym: Gymnasium environment of aircraft anti-skid braking with persistent brake wear.

Importing the package registers ``brake_env/AircraftBrake-v0`` and ``brake_env/AircraftBrake-v1``
(the learning task: tire wear, a reward that skidding does not pay, history, randomized
training scenarios; see the env docstring's Version History).
"""

from gymnasium.envs.registration import register, registry

from .landing import BrakeCampaign
from .params import CONFIGS, RUNWAYS, SCENARIO_NAMES, SCENARIOS, ModelParams, SimulationParams, get_scenario
from .wear import BrakeState, DegradationProfile, profile

__version__ = "0.5.0"
ENV_ID = "brake_env/AircraftBrake-v0"
ENV_ID_V1 = "brake_env/AircraftBrake-v1"
ENV_IDS = {"v0": ENV_ID, "v1": ENV_ID_V1}
"""The registered ids by short version name (``brake train --env v1``)."""

for _version, _id in enumerate((ENV_ID, ENV_ID_V1)):
    if _id not in registry:
        register(
            id=_id,
            entry_point="brake_env.env:AircraftBrakeEnv",
            vector_entry_point="brake_env.vector:make_vector_env",
            max_episode_steps=None,
            # (gymnasium's PassiveEnvChecker breaks the env for good when its first reset raises, as a
            # refused option must: its first step then fails; the env is checked by check_env in the tests)
            disable_env_checker=True,
            kwargs={"version": _version},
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
    "ENV_IDS",
    "ENV_ID_V1",
    "ModelParams",
    "RUNWAYS",
    "SCENARIOS",
    "SCENARIO_NAMES",
    "SimulationParams",
    "get_scenario",
    "profile",
]
