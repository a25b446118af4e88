"""A Gymnasium environment on the validated yacht, and the NMPC as its expert policy.

Importing this package registers ``sailnav/Yacht-v0`` (and ``sailnav/YachtDiscrete-v0``)::

    import gymnasium as gym
    import sailnav.env

    env = gym.make("sailnav/Yacht-v0", scenario="tacking_deterministic")
    expert = sailnav.env.NMPCExpert.from_env(env)
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(expert(obs, info))

``gymnasium.make_vec("sailnav/Yacht-v0", num_envs=n, scenario=...)`` gives
:class:`YachtVectorEnv` (the boats stepped together in one process);
:class:`YachtAsyncVectorEnv` splits them over worker processes.

Needs the ``[gym]`` extra (``gymnasium``). See ``docs/env.md``.
"""

from sailnav.env.expert import NMPCExpert
from sailnav.env.registration import DISCRETE_ID, ENV_ID, register
from sailnav.env.reward import RewardSpec
from sailnav.env.spaces import OBS_NAMES, REFERENCE_OBS_NAMES, ActionMap
from sailnav.env.vector import YachtVectorEnv
from sailnav.env.vector_async import YachtAsyncVectorEnv
from sailnav.env.yacht_env import EnvSettings, YachtEnv

register()

__all__ = ["DISCRETE_ID", "ENV_ID", "OBS_NAMES", "REFERENCE_OBS_NAMES", "ActionMap",
           "EnvSettings", "NMPCExpert", "RewardSpec", "YachtAsyncVectorEnv", "YachtEnv",
           "YachtVectorEnv", "register"]
