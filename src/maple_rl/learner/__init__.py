"""The learner: hybrid SAC (networks, losses, updates) and the replay buffer; torch, numpy and numba only."""

from maple_rl.learner.config import SACConfig
from maple_rl.learner.noise import UpdateNoise
from maple_rl.learner.replay import Batch, ReplayBuffer
from maple_rl.learner.sac import HybridSAC

__all__ = ["Batch", "HybridSAC", "ReplayBuffer", "SACConfig", "UpdateNoise"]
