"""A gymnasium environment for disturbance studies and learned pushes or corrections
(application layer: it may import planners, controllers and scenarios).

``import rfp_sim`` registers it as ``rfp_sim/Disturbance-v0``::

    import gymnasium, rfp_sim
    env = gymnasium.make("rfp_sim/Disturbance-v0", objective="gE", action_mode="force",
                         disturbance="impulse", disturbance_params={"peak": 200.0})
"""

from rfp_sim.env.disturbance_env import DisturbanceEnv as DisturbanceEnv
from rfp_sim.env.observation_slices import observation_slices as observation_slices
from rfp_sim.env.settings import EpisodeSettings as EpisodeSettings
