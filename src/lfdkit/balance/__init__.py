"""Dynamically balanced humanoid motion (paper 002, section III): PCA action space, sensor-based state,
GP sensorimotor forward model and constrained exploration in MuJoCo physics."""

from lfdkit.balance.action_space import ActionSpace
from lfdkit.balance.pdb import BalanceResult, ForwardModel, stabilize
from lfdkit.balance.sensing import StateReader

__all__ = ["ActionSpace", "StateReader", "ForwardModel", "BalanceResult", "stabilize"]
