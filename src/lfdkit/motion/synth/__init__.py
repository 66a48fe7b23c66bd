"""Procedural demonstrations: lfdkit's embedded default data (no third-party mocap is shipped)."""

from lfdkit.motion.synth.body import make_skeleton
from lfdkit.motion.synth.generate import ARM_ACTIONS, PAIR_KINDS, SINGLE_KINDS, min_jerk, synth

__all__ = ["synth", "make_skeleton", "min_jerk", "SINGLE_KINDS", "PAIR_KINDS", "ARM_ACTIONS"]
