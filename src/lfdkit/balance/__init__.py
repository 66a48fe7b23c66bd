"""Layers of dynamically balanced humanoid motion (paper 002, section III): the PCA action space, the
sensor-based state and the GP sensorimotor forward model. The exploration that uses them is the system
:mod:`lfdkit.systems.balance` (``stabilize``)."""

from lfdkit.balance.action_space import ActionSpace
from lfdkit.balance.forward_model import ForwardModel
from lfdkit.balance.sensing import StateReader

__all__ = ["ActionSpace", "StateReader", "ForwardModel"]
