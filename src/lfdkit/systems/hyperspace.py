"""Paper 001: latent hyperspace for human-robot collaboration (CLI ``lfdkit hyperspace fit|imitate``,
scenes in :mod:`lfdkit.systems.hrc`, results in docs/hyperspace.md and ``bench/hyperspace_tables.py``).

1. training actions: human arm demonstrations and the robot's poses for the same frames from
   kinesthetic pairing (``arm`` retargeting) (:func:`paired_actions`);
2. one GPLVM per agent (human ``arm_xyz`` 9-D; robot arm joints), 2-D latents (:class:`Hyperspace`);
3. a RANSAC homography T from the human latent to the robot latent on corresponding frames (Alg. 1);
4. INV-Tr: a grid of robot configurations within the joint limits projected into the robot latent,
   kept where the GPLVM reproduces them, then scattered-data interpolation latent -> joints;
5. novel actions: human trajectory -> human latent -> T -> robot latent -> INV-Tr -> joints, scored by
   ERROR_Traj (Eq. 15) and ERROR_Latent (Eq. 16) (:meth:`Hyperspace.reproduce`).

Beyond the paper, ``decoder="shared"`` reproduces through one latent space shared by both agents (the GPCCA
core, :class:`lfdkit.latent.SharedGPLVM`, 3-D by default): the human arm is projected into it and the robot's
joints are its GP mean there, with no map between two 2-D spaces and no INV-Tr grid in between. The paper's
pieces (both 2-D spaces, T, INV-Tr, the repertoire) are still fitted: the HRC tasks and the plots use them.
``decoder="direct"`` is the reference without any latent space: GP regression from the human arm to the joints.
``decoder="task"`` decodes in task space: GP regression from the human arm to the robot's hand (and elbow)
positions of the paired frames, then the pairing's own IK (:func:`lfdkit.robots.retarget.track_arm_targets`)
resolves the arm's redundancy the same way for every person.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.base import Model, Result, nest, unnest
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.latent import GPLVM, GPRegression, SharedGPLVM
from lfdkit.latent.correspondence import MAP_KINDS, LatentMap, fit_latent_map, intrinsic_dimension
from lfdkit.latent.gplvm import check_back_constraint
from lfdkit.latent.inverse_grid import idw_interpolate, manifold_grid
from lfdkit.latent.kernels import RBF
from lfdkit.progress import stage
from lfdkit.robots.robot import Robot
from lfdkit.systems.hyperspace_data import Action, normalized_arm, paired_actions, task_features  # noqa: F401

__all__ = ["Action", "paired_actions", "Hyperspace", "ManifoldDistance", "VARIANCE_LIMIT", "RESIDUAL_LIMIT",
           "DECODERS"]

# The multiscale start rule every hyperspace figure was measured with (the starts compared on the coarsest
# level, fitted there to 1e-9). The GP core's default (issue 22) was chosen on GP likelihood; on the
# hyperspace's own figures it moves JACO's Table I both ways (docs/hyperspace.md), so the hyperspace keeps
# this rule until its benchmarks choose.
_START_RULE = {"compare_rows": 0, "coarse_tol": 1e-9}

#: how :meth:`Hyperspace.reproduce` turns a human arm into robot joints: "paper" (human latent -> T -> robot
#: latent -> INV-Tr), "shared" (one latent space of both agents: human arm -> shared latent -> joints) or
#: "direct" (no latent space: GP regression from the human arm to the joints, the reference for the others) or
#: "task" (GP regression from the human arm to the robot's hand and elbow positions, then the pairing's IK)
DECODERS = ("paper", "shared", "direct", "task")

# A frame is off the training manifold when its latent point is less than half explained by the training
# latents (the GP's predictive variance above half its prior variance: beyond about a length scale from every
# training point), or when the latent's decoding misses the observed elbow or wrist by more than a quarter of
# the arm's length (the latent lands among the training points, but the pose is not one of theirs). Fixed
# rules, not fitted to any clip (docs/hyperspace.md says how they were chosen).
VARIANCE_LIMIT = 0.5
RESIDUAL_LIMIT = 0.25


@dataclass(frozen=True)
class ManifoldDistance(Result):
    """How far a human arm trajectory lies from the human GPLVM's training manifold, per frame (T,).

    latent_variance : the predictive variance at the frame's latent point over the kernel's prior variance
        (noise removed): 0 on the training latents, 1 far from all of them
    reconstruction_error : the decoding's larger miss of the observed elbow and wrist, in arm lengths (metres
        for a model fitted with ``normalize=False``)
    reconstruction_z : root mean square over the pose's dimensions of (decoded - observed) / predictive std
    off_manifold : bool, ``latent_variance > VARIANCE_LIMIT`` or ``reconstruction_error > RESIDUAL_LIMIT``
    """

    latent_variance: np.ndarray
    reconstruction_error: np.ndarray
    reconstruction_z: np.ndarray
    off_manifold: np.ndarray

    @property
    def fraction(self) -> float:
        """The share of flagged frames."""
        return float(np.mean(self.off_manifold)) if len(self.off_manifold) else 0.0

    def metrics(self) -> dict[str, Any]:
        """Report entries: the share of flagged frames, the first flagged frames, the two distances' summaries."""
        return {
            "off_manifold_fraction": self.fraction,
            "off_manifold_first_frames": [int(i) for i in np.flatnonzero(self.off_manifold)[:10]],
            "latent_variance_mean": float(np.mean(self.latent_variance)),
            "reconstruction_error_median": float(np.median(self.reconstruction_error)),
            "reconstruction_z_median": float(np.median(self.reconstruction_z)),
        }

def _check_decoder(decoder: str, shared_dim: int) -> None:
    if decoder not in DECODERS:
        raise InvalidArgument(f"decoder must be one of {', '.join(DECODERS)}, got {decoder!r}")
    if not 1 <= int(shared_dim) <= 8:
        raise InvalidArgument(f"shared_dim must be 1..8, got {shared_dim}")


MODEL_KIND = "Hyperspace"
_PARAMS = (
    "latent_dim",
    "hyper",
    "map_kind",
    "warp_smoothing",
    "ransac_threshold",
    "ransac_trials",
    "grid_steps",
    "max_iter",
    "max_frames",
    "normalize",
    "smooth",
    "seed",
    "back_constraint",
    "decoder",
    "shared_dim",
)


class Hyperspace(Model):
    """Human and robot latent spaces, the RANSAC map between them, and INV-Tr.

    Parameters
    ----------
    latent_dim : latent dimension of both spaces (the paper: 2; the fitted model reports the
        Levina-Bickel intrinsic-dimension estimate of each agent's data as ``intrinsic_dim_``)
    hyper : "learned" (ML-II kernel hyperparameters) or "paper" (alpha = 1, gamma = 2 fixed: RBF variance 1,
        lengthscale 1/sqrt(2); the noise is still learned)
    map_kind : "homography" (the paper), "affine" or "warp" (the homography plus a thin-plate-spline
        warp of its residuals, ``warp_smoothing`` its regularisation: see
        :func:`lfdkit.latent.correspondence.fit_latent_map`); ransac_threshold, ransac_trials : RANSAC settings
    grid_steps : values per joint in the INV-Tr grid (within the joint limits)
    max_frames : the GPLVMs are fitted on at most this many evenly spaced training frames (exact GPs
        cost O(N^3); thirty 3-s actions at 30 Hz are 2700 frames)
    smooth : Gaussian smoothing (sigma, frames) of the mapped robot-latent trajectory and of the INV-Tr joints
        in :meth:`reproduce` (0: frame by frame, as the paper; 1 lowers ERROR_Traj by about 10 %)
    normalize : express the human arm relative to its shoulder in units of the person's arm length, so
        demonstrators of different sizes share one latent space (``False``: the paper's raw 9-D vector)
    back_constraint : ``None`` (the paper) or the lengthscale of back-constrained GPLVMs for both agents
        (:class:`lfdkit.latent.GPLVM`): new demonstrations project consistently into both latent spaces
        (2.0 with the warp map: ERROR_Latent about halves, docs/hyperspace.md)
    decoder : "paper" (INV-Tr of the mapped robot latent) or "shared": a ``shared_dim``-D scaled GPLVM of both
        agents' training frames (ML-II kernel), the human arm projected into it (inverse-GP start, refined), the
        robot joints its GP mean (smoothed by ``smooth``, clipped to the limits); or "direct": GP regression
        (ARD RBF) from the normalised human arm to the robot joints on the same frames, no latent space between
        (smoothed and clipped alike); or "task": GP regression (ARD RBF + linear) from the human arm relative to
        its shoulder (:func:`task_features`) to the robot's end-effector (and, where the mapping weights it, elbow)
        positions of the paired frames (not smoothed), followed by the kinesthetic pairing's IK with corner
        escapes (:func:`lfdkit.robots.retarget.track_arm_targets`; :meth:`reproduce` then needs the robot). See docs/hyperspace.md
    """

    def __init__(
        self,
        *,
        latent_dim: int = 2,
        hyper: str = "paper",
        map_kind: str = "homography",
        warp_smoothing: float = 0.03,
        ransac_threshold: float | None = None,
        ransac_trials: int = 1000,
        grid_steps: int = 6,
        max_iter: int = 500,
        max_frames: int = 600,
        normalize: bool = True,
        smooth: float = 1.0,
        seed: int = 0,
        back_constraint: float | None = None,
        decoder: str = "paper",
        shared_dim: int = 3,
    ) -> None:
        _check_decoder(decoder, shared_dim)
        if hyper not in ("learned", "paper"):
            raise InvalidArgument(f"hyper must be 'learned' or 'paper', got {hyper!r}")
        if not 1 <= int(latent_dim) <= 8:
            raise InvalidArgument(f"latent_dim must be 1..8, got {latent_dim}")
        if map_kind not in MAP_KINDS or not warp_smoothing >= 0:
            raise InvalidArgument(
                f"need map_kind in {MAP_KINDS} and warp_smoothing >= 0, got {map_kind!r}, {warp_smoothing}"
            )
        if not float(smooth) >= 0:
            raise InvalidArgument(f"smooth must be >= 0 frames, got {smooth!r}")
        check_back_constraint(back_constraint)  # checked before any fitting
        # stored as given (the model protocol: get_params returns exactly the constructor's arguments)
        self.latent_dim, self.hyper, self.map_kind, self.warp_smoothing = latent_dim, hyper, map_kind, warp_smoothing
        self.ransac_threshold, self.ransac_trials = ransac_threshold, ransac_trials
        self.grid_steps, self.max_iter, self.seed = grid_steps, max_iter, seed
        self.max_frames = max_frames
        self.normalize = normalize
        self.smooth = smooth
        self.back_constraint = back_constraint
        self.decoder, self.shared_dim = decoder, shared_dim

    def _gplvm(self, Y: np.ndarray, X_init: np.ndarray | None = None) -> GPLVM:
        if self.hyper == "paper":  # alpha = 1, gamma = 2: RBF variance 1, lengthscale 1/sqrt(2), both fixed
            kernel = RBF(self.latent_dim, 1.0, 1.0 / np.sqrt(2.0), ard=False, fixed=("variance", "lengthscale0"))
            return GPLVM(
                self.latent_dim,
                kernel=kernel,
                max_iter=self.max_iter,
                seed=self.seed,
                n_restarts=1,
                back_constraint=self.back_constraint,
                **_START_RULE,
            ).fit(Y, X_init)
        return GPLVM(
            self.latent_dim, max_iter=self.max_iter, seed=self.seed, back_constraint=self.back_constraint, **_START_RULE
        ).fit(Y, X_init)

    def _human(self, X: np.ndarray) -> np.ndarray:
        return normalized_arm(X) if self.normalize else X

    def fit(self, actions: list[Action], robot: Robot, side: str = "right") -> Hyperspace:
        if not actions:
            raise DataError("no training actions")
        self._forget()  # a refit must not keep the INV-Tr KD-tree of the last fit
        H = np.concatenate([self._human(a.human) for a in actions])
        R = np.concatenate([a.robot for a in actions])
        F = np.concatenate([task_features(a.human) for a in actions])
        if len(H) > self.max_frames:
            rows = np.linspace(0, len(H) - 1, self.max_frames).round().astype(int)
            H, R, F = H[rows], R[rows], F[rows]
        arm = robot.mapping["arms"][side]
        self.robot_, self.side_, self.joints_ = robot.name, side, list(arm["joints"])
        idx = robot.joint_index(self.joints_)
        self.lower_, self.upper_ = robot.lower[idx], robot.upper[idx]
        # the task-space decoder's training pairs: the human arm's features and where the paired joints put the
        # robot's hand (and elbow, if the mapping's IK weights it): kept with the model, so that
        # :meth:`with_decoder` can fit it without the robot
        frames = [arm["end_effector"]] + ([arm["elbow"]] if arm.elbow_cost > 0 else [])
        self.task_x_ = F
        self.task_y_ = robot.fk(self.full_joints(R, robot), frames).reshape(len(R), -1)
        self.actions_ = [a.name for a in actions]
        self.action_frames_ = np.array([len(a.human) for a in actions])
        # constant columns (a shoulder that never moves in the body frame, a gripper) carry no information
        self.hcols_ = np.flatnonzero(H.std(0) > 1e-9)
        self.rcols_ = np.flatnonzero(R.std(0) > 1e-9)
        self.hconst_, self.rconst_ = H.mean(0), R.mean(0)
        self.intrinsic_dim_ = {
            "human": intrinsic_dimension(H[:, self.hcols_]),
            "robot": intrinsic_dimension(R[:, self.rcols_]),
        }
        with stage(f"human GPLVM on {len(H)} frames"):
            self.human_model_ = self._gplvm(H[:, self.hcols_])
        # the robot's latent points start from the human's for the same frames (the frames correspond), so
        # the two spaces come out alike and the RANSAC map between them is close to a similarity
        with stage(f"robot GPLVM on {len(R)} frames"):
            self.robot_model_ = self._gplvm(R[:, self.rcols_], self.human_model_.X_)
        with stage("inverse GPs, RANSAC map, INV-Tr grid and repertoire"):
            self._fit_maps(actions, robot, idx)
        self._fit_decoder()
        return self

    def with_decoder(self, decoder: str, shared_dim: int | None = None) -> Hyperspace:
        """This fitted model with another decoder, fitted on the same training frames; the paper's pieces (both
        2-D spaces, T, INV-Tr, the repertoire) are shared, not refitted. A new model; this one is unchanged."""
        import copy

        self._check_is_fitted()
        new = copy.copy(self)
        new.decoder = decoder
        new.shared_dim = self.shared_dim if shared_dim is None else shared_dim
        _check_decoder(new.decoder, new.shared_dim)
        for k in ("shared_model_", "direct_model_", "task_model_"):
            new.__dict__.pop(k, None)
        new._fit_decoder()
        return new

    def _training_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The training frames both GPLVMs were fitted on, human (N, len(hcols_)) and robot (N, len(rcols_))."""
        return self.human_model_.observations(0), self.robot_model_.observations(0)

    def _fit_decoder(self) -> None:
        if self.decoder == "paper":
            return
        H, R = self._training_pairs()
        if self.decoder == "shared":
            with stage(f"shared {self.shared_dim}-D GPLVM of both agents on {len(H)} frames"):
                self.shared_model_ = SharedGPLVM(self.shared_dim, max_iter=300, seed=self.seed, **_START_RULE).fit([H, R])
                self.shared_model_.fit_inverse(0)
        elif self.decoder == "direct":
            with stage(f"GP regression human arm -> robot joints on {len(H)} frames"):
                self.direct_model_ = GPRegression().fit(H, R)
        else:
            if not hasattr(self, "task_x_"):
                raise DataError("this model file has no task-space training pairs (saved before the task decoder): refit it")
            with stage(f"GP regression human arm -> robot hand positions on {len(self.task_x_)} frames"):
                # linear + RBF: a mapping's hand target is linear in the shoulder-relative arm (the pairing's
                # scaling), so the linear part carries it beyond the training poses and the RBF the rest
                self.task_model_ = GPRegression("rbf+linear").fit(self.task_x_, self.task_y_)

    def _fit_maps(self, actions: list[Action], robot: Robot, idx: list[int]) -> None:
        self.human_model_.fit_inverse(0)
        self.robot_model_.fit_inverse(0)
        self.map_ = fit_latent_map(
            self.human_model_.X_,
            self.robot_model_.X_,
            kind=self.map_kind,
            threshold=self.ransac_threshold,
            max_trials=self.ransac_trials,
            smoothing=self.warp_smoothing,
            seed=self.seed,
        )
        self._build_inv_tr(robot, idx)
        self.repertoire_ = self._repertoire(actions)

    def _repertoire(self, actions: list[Action]) -> dict[str, np.ndarray]:
        """Action kind -> robot-latent trajectory (T, Q) of its medoid demonstration (the learned repertoire)."""
        out = {}
        for name in dict.fromkeys(a.name for a in actions):
            demos = [a.robot for a in actions if a.name == name]
            s = np.linspace(0, 1, 50)
            R = np.array([np.array([np.interp(s, np.linspace(0, 1, len(r)), c) for c in r.T]).T for r in demos])
            cost = np.abs(R[:, None] - R[None]).mean((2, 3)).sum(1)
            best = demos[int(np.argmin(cost))]
            out[name] = self.robot_model_.project(best[:, self.rcols_], 0, max_iter=50)
        return out

    def action_joints(self, name: str, robot: Robot, fps: float = 30.0) -> np.ndarray:
        """The repertoire action ``name`` as the robot's whole joint vector (T, n) at ``fps``: INV-Tr of its
        latent trajectory, followed within the arm's limits (:func:`lfdkit.robots.feasibility.clamp_to_limits`)."""
        from lfdkit.robots.feasibility import Limits, clamp_to_limits

        if name not in self.repertoire_:
            raise InvalidArgument(f"no action {name!r} in the repertoire ({', '.join(self.repertoire_)})")
        q = clamp_to_limits(self.inv_tr(self.repertoire_[name]), fps, Limits.of(robot, self.joints_))
        return self.full_joints(q, robot)

    # ------------------------------------------------------------------ INV-Tr
    def _build_inv_tr(self, robot: Robot, idx: list[int]) -> None:
        lo = np.maximum(self.lower_, -np.pi)
        hi = np.minimum(self.upper_, np.pi)
        grid = manifold_grid(self.robot_model_, lo, hi, self.rcols_, self.rconst_, self.grid_steps)
        self.grid_q_, self.grid_x_, self.grid_size_ = grid.values, grid.latent, grid.candidates

    def inv_tr(self, X: np.ndarray, k: int = 4) -> np.ndarray:
        """Robot latent points (M, 2) -> joint angles (M, k_joints): inverse-distance interpolation of the
        k nearest INV-Tr grid pairs (scipy KD-tree), clipped to the joint limits."""
        from scipy.spatial import cKDTree

        if not hasattr(self, "_tree"):
            self._tree = cKDTree(self.grid_x_)
        return np.clip(idw_interpolate(self._tree, self.grid_q_, X, k), self.lower_, self.upper_)

    # ------------------------------------------------------------------ reproduction
    def reproduce(self, human_arm: np.ndarray, robot: Robot | None = None) -> dict[str, np.ndarray]:
        """Human arm trajectory (T, 9) m at 30 Hz -> human latent, mapped robot latent, robot joints (T, k); the
        task decoder also returns its hand targets ``ee_targets`` (T, 3) m and needs ``robot`` (the model's)."""
        human_arm = np.atleast_2d(np.asarray(human_arm, float))
        if human_arm.shape[1] != 9:
            raise DataError(f"human arm observations must be (T, 9), got {human_arm.shape}")
        if self.decoder == "task" and robot is None:
            raise InvalidArgument("the task decoder follows its hand targets with the robot's IK: pass robot")
        if robot is not None:
            self.check_robot(robot)
        Y = self._human(human_arm)[:, self.hcols_]
        xa = self.human_model_.project(Y, 0, max_iter=50)
        if self.decoder == "paper":
            xr, q = self.decode(self.map_.apply(xa))
            return {"human_latent": xa, "robot_latent": xr, "joints": q}
        extra: dict[str, np.ndarray] = {}
        if self.decoder == "task":
            assert robot is not None
            q, extra = self._follow_task_targets(human_arm, robot)
        else:
            q = np.tile(self.rconst_, (len(Y), 1))
            if self.decoder == "shared":
                xs = self.shared_model_.project(Y, 0, max_iter=50)
                q[:, self.rcols_] = self.shared_model_.predict(xs, 1, return_var=False)
                extra = {"shared_latent": xs}
            else:
                q[:, self.rcols_] = self.direct_model_.predict(Y)
            q = np.clip(self._smoothed(q), self.lower_, self.upper_)
        # the robot-latent point of the joints the robot runs (ERROR_Latent, the plots)
        xr = self.robot_model_.project(q[:, self.rcols_], 0, max_iter=50)
        return {"human_latent": xa, "robot_latent": xr, "joints": q} | extra

    def _follow_task_targets(self, human_arm: np.ndarray, robot: Robot) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The task decoder: predicted hand (and elbow) targets, clamped above the mapping's workspace
        floor as the pairing's are, followed by the pairing's IK -> (arm joints (T, k), {"ee_targets": (T, 3)})."""
        from lfdkit.robots.retarget import clamp_to_workspace, track_arm_targets

        # not smoothed: ``smooth`` is for the latent decoders, whose mapped point hops between neighbouring
        # demonstrations' tracks; the GP mean of the hand follows the arm, and smoothing it shortens the path
        P = self.task_model_.predict(task_features(human_arm))
        ee, el = P[:, :3].copy(), (P[:, 3:6].copy() if P.shape[1] >= 6 else None)
        clamp_to_workspace(robot, ee, el)
        Q, _ = track_arm_targets(robot, self.side_, ee, el, escape=True)
        q = np.clip(Q[:, robot.joint_index(self.joints_)], self.lower_, self.upper_)
        return q, {"ee_targets": ee}

    def manifold_distance(self, human_arm: np.ndarray, human_latent: np.ndarray | None = None) -> ManifoldDistance:
        """How far a human arm trajectory (T, 9) m lies from the training manifold, per frame; ``human_latent``
        (T, Q): its projection when already computed (:meth:`reproduce`'s ``human_latent``)."""
        g = self.human_model_
        Y = self._human(np.atleast_2d(np.asarray(human_arm, float)))[:, self.hcols_]
        x = g.project(Y, 0, max_iter=50) if human_latent is None else np.asarray(human_latent, float)
        v, z, decoded = g.manifold_distance(Y, x, 0)
        miss = np.zeros((len(Y), 9))
        miss[:, self.hcols_] = decoded - Y  # the other columns are constant
        err = np.linalg.norm(miss.reshape(-1, 3, 3), axis=2).max(axis=1)
        return ManifoldDistance(v, err, z, (v > VARIANCE_LIMIT) | (err > RESIDUAL_LIMIT))

    def decode(self, xr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A robot-latent trajectory (T, Q) -> (the trajectory after ``smooth``, its INV-Tr joints (T, k))."""
        xr = self._smoothed(xr)
        return xr, np.clip(self._smoothed(self.inv_tr(xr)), self.lower_, self.upper_)

    def _smoothed(self, a: np.ndarray) -> np.ndarray:
        """A trajectory (T, k) after ``smooth`` (Gaussian, sigma in frames; unchanged for 0 or one frame)."""
        if self.smooth > 0 and len(a) > 1:
            from scipy.ndimage import gaussian_filter1d

            return gaussian_filter1d(a, self.smooth, axis=0, mode="nearest")
        return a

    def map_inverse(self, X_robot: np.ndarray) -> np.ndarray:
        """Robot latent points (M, Q) -> actor latent points through the inverse of T."""
        return self.map_.inverse(X_robot)

    def check_robot(self, robot: Robot) -> None:
        if robot.name != self.robot_:
            raise DataError(f"the model was trained for robot {self.robot_!r}, not {robot.name!r}")

    def full_joints(self, arm_joints: np.ndarray, robot: Robot) -> np.ndarray:
        """Arm joint angles (T, k) -> the robot's whole joint vector (T, n), other joints at neutral."""
        q = np.tile(robot.neutral, (len(arm_joints), 1))
        q[:, robot.joint_index(self.joints_)] = arm_joints
        return q

    def errors(
        self, out: dict[str, np.ndarray], robot: Robot, ee_target: np.ndarray, robot_joints: np.ndarray
    ) -> dict[str, float]:
        """ERROR_Traj (mean end-effector distance to the shoulder-aligned, scaled human wrist, metres),
        ERROR_Latent (mean Mahalanobis distance between the mapped trajectory and the robot's own;
        ``error_latent_sq`` the mean of its square, Eq. 16 as the paper prints it),
        ``path_length_ratio``: the end effector's path length over the human wrist's (1 = as long; above 1
        = jitter or detours, which ERROR_Traj averages away) and ``error_traj_own_joints_m``: the ERROR_Traj of
        the robot's own paired joints ``robot_joints`` projected into its latent space and decoded by INV-Tr
        (smoothed as :meth:`reproduce`): how well the latent space and INV-Tr hold this motion, whatever the
        map. Not a bound: where the robot's own joints project onto another demonstration's track, the
        mapped actor path can decode better (NAO's push_forward, docs/hyperspace.md)."""
        arm = robot.mapping["arms"][self.side_]
        ee_of = lambda q: robot.fk(self.full_joints(q, robot), [arm["end_effector"]])[:, 0]  # noqa: E731
        ee = ee_of(out["joints"])
        err_traj = float(np.mean(np.linalg.norm(ee - ee_target, axis=1)))
        human_path = float(np.linalg.norm(np.diff(ee_target, axis=0), axis=1).sum())
        ratio = float(np.linalg.norm(np.diff(ee, axis=0), axis=1).sum()) / max(human_path, 1e-9)
        own = self.robot_model_.project(np.asarray(robot_joints)[:, self.rcols_], 0, max_iter=50)
        own_err = float(np.mean(np.linalg.norm(ee_of(self.decode(own)[1]) - ee_target, axis=1)))
        maha = self.mahalanobis(out["robot_latent"], own)
        return {
            "error_traj_m": err_traj,
            "error_latent": float(maha.mean()),
            "error_latent_sq": float(np.mean(maha**2)),
            "path_length_ratio": ratio,
            "error_traj_own_joints_m": own_err,
        }

    def mahalanobis(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Distances (M,) between robot-latent points A and B (M, Q) under the covariance of the robot's
        training latent points (ERROR_Latent's metric, in units of the latent spread)."""
        d = np.atleast_2d(A) - np.atleast_2d(B)
        return np.sqrt(np.einsum("ti,ij,tj->t", d, np.linalg.inv(np.atleast_2d(np.cov(self.robot_model_.X_.T))), d))

    def map_residual(self) -> float:
        """Mean :meth:`mahalanobis` distance between the map of the actor's training latent points and the
        robot's latent points of the same frames: ERROR_Latent on the map's own training correspondences (a
        new demonstration's ERROR_Latent is rarely below it)."""
        return float(self.mahalanobis(self.map_.apply(self.human_model_.X_), self.robot_model_.X_).mean())

    # ------------------------------------------------------------------ files
    def to_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._check_is_fitted()
        arrays: dict[str, np.ndarray] = {
            "H": self.map_.H,
            "inliers": self.map_.inliers,
            **({"warp_src": self.map_.src, "warp_dst": self.map_.dst} if self.map_.kind == "warp" else {}),
            "grid_q": self.grid_q_,
            "grid_x": self.grid_x_,
            "lower": self.lower_,
            "upper": self.upper_,
            "action_frames": self.action_frames_,
            "hcols": self.hcols_,
            "rcols": self.rcols_,
            "hconst": self.hconst_,
            "rconst": self.rconst_,
            **{f"repertoire/{k}": v for k, v in self.repertoire_.items()},
            **({"task_x": self.task_x_, "task_y": self.task_y_} if hasattr(self, "task_x_") else {}),
        }
        meta: dict[str, Any] = {
            "human_model": nest("human", self.human_model_, arrays),
            "robot_model": nest("robot", self.robot_model_, arrays),
            **({"shared_model": nest("shared", self.shared_model_, arrays)} if self.decoder == "shared" else {}),
            **({"direct_model": nest("direct", self.direct_model_, arrays)} if self.decoder == "direct" else {}),
            **({"task_model": nest("task", self.task_model_, arrays)} if self.decoder == "task" else {}),
            "robot": self.robot_,
            "side": self.side_,
            "joints": self.joints_,
            "actions": self.actions_,
            "intrinsic_dim": self.intrinsic_dim_,
            "grid_size": self.grid_size_,
        }
        return arrays, meta

    @classmethod
    def from_state(cls, a: dict[str, np.ndarray], meta: dict[str, Any]) -> Hyperspace:
        if "params" not in meta:  # files of lfdkit 0.1 before the model protocol: parameters at the top level
            meta = {**meta, "params": {k: meta[k] for k in _PARAMS if k in meta}}
        h = cls._from_params(meta)
        h.human_model_ = unnest(GPLVM, "human", a, meta["human_model"])
        h.robot_model_ = unnest(GPLVM, "robot", a, meta["robot_model"])
        if h.decoder == "shared":
            h.shared_model_ = unnest(SharedGPLVM, "shared", a, meta["shared_model"])
        if h.decoder == "direct":
            h.direct_model_ = unnest(GPRegression, "direct", a, meta["direct_model"])
        if h.decoder == "task":
            h.task_model_ = unnest(GPRegression, "task", a, meta["task_model"])
        if "task_x" in a:
            h.task_x_, h.task_y_ = a["task_x"], a["task_y"]
        warp = (a["warp_src"], a["warp_dst"], h.warp_smoothing) if h.map_kind == "warp" else ()
        h.map_ = LatentMap(a["H"], h.map_kind, a["inliers"], *warp)
        h.grid_q_, h.grid_x_, h.lower_, h.upper_ = a["grid_q"], a["grid_x"], a["lower"], a["upper"]
        h.action_frames_ = a["action_frames"]
        h.hcols_, h.rcols_, h.hconst_, h.rconst_ = a["hcols"], a["rcols"], a["hconst"], a["rconst"]
        h.robot_, h.side_, h.joints_, h.actions_ = meta["robot"], meta["side"], meta["joints"], meta["actions"]
        h.intrinsic_dim_, h.grid_size_ = meta["intrinsic_dim"], meta["grid_size"]
        h.repertoire_ = {k.split("/", 1)[1]: v for k, v in a.items() if k.startswith("repertoire/")}
        return h
