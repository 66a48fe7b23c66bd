"""Building blocks of paper 003 (learning interactions from human-human demonstrations).

:mod:`~lfdkit.interact.frames` the people's own frame, :mod:`~lfdkit.interact.posture` posture spaces,
key poses and segmentation, :mod:`~lfdkit.interact.selection` interaction selection (the nearest
demonstrated moments, our phase HMM, the paper's HMM) and the Euclidean baseline, :mod:`~lfdkit.interact.mesh` interaction meshes and their Laplacian deformation.
The system that combines them is :mod:`lfdkit.systems.interaction`.
"""

from lfdkit.interact.frames import PairFrame, pair_frame
from lfdkit.interact.mesh import TOPOLOGIES, deform, mesh_edges, segment_weights
from lfdkit.interact.posture import PostureSpace, fit_key_poses, segment_trajectory
from lfdkit.interact.selection import (
    EuclideanSelector,
    HMMSelector,
    MomentsSelector,
    PhaseHMMSelector,
    causal_velocity,
    delay_embed,
)

__all__ = [
    "PairFrame",
    "pair_frame",
    "PostureSpace",
    "fit_key_poses",
    "segment_trajectory",
    "HMMSelector",
    "PhaseHMMSelector",
    "MomentsSelector",
    "causal_velocity",
    "delay_embed",
    "EuclideanSelector",
    "TOPOLOGIES",
    "mesh_edges",
    "segment_weights",
    "deform",
]
