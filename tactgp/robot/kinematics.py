"""UR10 kinematics: pytorch_kinematics FK/Jacobian, closed-form IK, Cartesian paths, and
the arm's tool driver.

Two descriptions of the same arm, built from one model: :func:`tactgp.robot.arm.arm_spec`
hands ``spec.to_xml()`` to pytorch_kinematics (FK, Jacobian, numerical IK), and the
closed-form UR IK (8 branches: shoulder left/right, wrist up/down, elbow up/down) uses
the DH table of :mod:`tactgp.robot.arm`. The closed form is what the robot uses (it
never fails on a reachable pose and is fast); the numerical route is kept as a check.

Compatibility shim: pytorch_kinematics 0.10.0 looks joint types up as
``JOINT_TYPE_MAP[joint.type[0]]``, an ``np.int32`` with mujoco >= 3.12; the map's keys are
``mjtJoint`` enums, whose equality refuses an ``np.int32``, so ``build_chain_from_mjcf``
raises ``KeyError: np.int32(3)``. :func:`patch_joint_type_map` re-keys the map by plain
ints, which match both; it is applied at import and pinned by a test.

Poses are world-frame; rotations are `3 x 3` matrices (world <- flange). Units: metres,
radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
import pytorch_kinematics as pk
import pytorch_kinematics.mjcf as pk_mjcf
import torch

from tactgp.errors import RobotError
from tactgp.robot import arm as arm_mod
from tactgp.robot.sim import Sim

#: The IK branches (rows of :meth:`ArmKinematics.ik_all`) with the elbow up and the
#: shoulder towards the workspace: the same arm posture, q4..q6 written two ways. They cover
#: all 328 probe segments with the tool axis down (docs/reachability.md).
WORKING_BRANCHES: tuple[int, ...] = (2, 5)

#: Branch validity: |sin q5| below this is the wrist singularity (q5 -> 0, pi).
MIN_SIN_Q5 = 0.05


def patch_joint_type_map() -> None:
    """Re-key pytorch_kinematics' MJCF joint-type map by plain ints (see module docstring).

    The enum keys compare equal to ints, so adding int keys beside them would be a no-op:
    the keys are replaced. Idempotent.
    """
    items = [(int(key), value) for key, value in pk_mjcf.JOINT_TYPE_MAP.items()]
    pk_mjcf.JOINT_TYPE_MAP.clear()
    pk_mjcf.JOINT_TYPE_MAP.update(items)


patch_joint_type_map()


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """`4 x 4` standard DH step Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def pose_matrix(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """`4 x 4` homogeneous transform from a position `3` and rotation `3 x 3`."""
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = position
    return T


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """`3 x 3` rotation of a MuJoCo quaternion (w, x, y, z)."""
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat, dtype=float))
    return m.reshape(3, 3)


def mat_to_quat(rotation: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion (w, x, y, z) of a `3 x 3` rotation."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(rotation, dtype=float).reshape(9))
    return q


def wrap_near(q: np.ndarray, reference: np.ndarray,
              limits: Sequence[tuple[float, float]] = arm_mod.JOINT_LIMITS) -> np.ndarray:
    """Shift each angle by multiples of 2 pi to the value nearest ``reference`` within limits.

    Returns NaN for a joint that no shift brings inside its limits.
    """
    # Scalar math: this runs at every control tick, where numpy's per-call cost dominates.
    two_pi = 2 * math.pi
    out = []
    for qj, rj, (lo, hi) in zip(np.asarray(q, dtype=float).tolist(),
                                np.asarray(reference, dtype=float).tolist(), limits):
        v = rj + math.remainder(qj - rj, two_pi)
        if v > hi:
            v -= two_pi
        elif v < lo:
            v += two_pi
        out.append(v if lo <= v <= hi else math.nan)
    return np.array(out)


class ArmKinematics:
    """Kinematics of the UR10 of :mod:`tactgp.robot.arm` standing at a given base pose.

    Args:
        base_position: `3` the base's world position (m).
        base_yaw: the base's yaw (rad).
        dtype: torch dtype of the pytorch_kinematics chain (float64 for checks).

    Attributes:
        chain: the pytorch_kinematics serial chain from the world to the flange site.
        base: `4 x 4` world <- base transform.
    """

    def __init__(
        self,
        base_position: tuple[float, float, float] = arm_mod.BASE_POSITION,
        base_yaw: float = arm_mod.BASE_YAW,
        dtype: torch.dtype = torch.float64,
    ) -> None:
        spec, self.handles = arm_mod.arm_spec(position=base_position, yaw=base_yaw)
        self.xml = spec.to_xml()
        self.base = arm_mod.base_transform(base_position, base_yaw)
        self._base_inv = _inv(self.base)
        self.dtype = dtype
        self.chain = pk.build_serial_chain_from_mjcf(self.xml, self.handles.flange_site).to(
            dtype=dtype
        )
        self.limits = np.asarray(arm_mod.JOINT_LIMITS)

    # -- forward kinematics ---------------------------------------------------------------

    def fk(self, q: np.ndarray | torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Flange pose by pytorch_kinematics.

        Args:
            q: `6` or `b x 6` joint angles.

        Returns:
            (position `b x 3`, rotation `b x 3 x 3`), world frame.
        """
        qt = torch.as_tensor(q, dtype=self.dtype)
        m = self.chain.forward_kinematics(qt.reshape(-1, 6)).get_matrix()
        return m[:, :3, 3], m[:, :3, :3]

    def jacobian(self, q: np.ndarray | torch.Tensor) -> torch.Tensor:
        """`b x 6 x 6` geometric Jacobian of the flange (linear rows first), world frame."""
        qt = torch.as_tensor(q, dtype=self.dtype).reshape(-1, 6)
        return self.chain.jacobian(qt)

    def fk_dh(self, q: np.ndarray) -> np.ndarray:
        """`4 x 4` world <- flange transform from the DH table (numpy, one configuration)."""
        T = self.base.copy()
        for j in range(6):
            T = T @ dh_transform(q[j], arm_mod.DH_D[j], arm_mod.DH_A[j], arm_mod.DH_ALPHA[j])
        return T

    # -- inverse kinematics ---------------------------------------------------------------

    def ik_all(self, position: np.ndarray, rotation: np.ndarray,
               branches: Sequence[int] | None = None) -> np.ndarray:
        """All 8 closed-form IK branches for a flange pose (world frame).

        Follows the standard UR derivation (joint 1 from the wrist centre's distance to the
        base axis, joint 5 from the flange's offset along the shoulder's normal, joint 6 from
        the flange's axes, then the planar 2R problem of joints 2, 3, and joint 4 as the
        remainder). Angles are in (-pi, pi]. Branch ``4 i + 2 j + k`` has shoulder sign
        (+, -)[i], wrist sign (+, -)[j], elbow sign (+, -)[k].

        Args:
            position: `3` flange position.
            rotation: `3 x 3` flange rotation (world <- flange).
            branches: compute only these rows (the others stay NaN); all when None.

        Returns:
            `8 x 6` joint angles; rows of unreachable or wrist-singular branches are NaN.
        """
        # Scalar arithmetic throughout: this runs at every control tick, and numpy's
        # per-call overhead on 4 x 4 matrices would dominate it.
        d1, _, _, d4, d5, d6 = arm_mod.DH_D
        a2, a3 = arm_mod.DH_A[1], arm_mod.DH_A[2]
        T = self._base_inv @ pose_matrix(position, rotation)
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = T[:3].tolist()
        sols = np.full((8, 6), np.nan)
        wanted = set(range(8)) if branches is None else set(branches)
        # Joint 1: the wrist centre p05 = p06 - d6 z6 lies d4 off the shoulder's plane.
        wx, wy = px - d6 * r02, py - d6 * r12
        r = math.hypot(wx, wy)
        if r < abs(d4):
            return sols
        psi, phi = math.atan2(wy, wx), math.acos(d4 / r)
        for i1, s1 in enumerate((1.0, -1.0)):
            q1 = psi + s1 * phi + math.pi / 2
            c1, n1 = math.cos(q1), math.sin(q1)
            # Joint 5: the flange's offset along the shoulder plane's normal.
            arg5 = (px * n1 - py * c1 - d4) / d6
            if abs(arg5) > 1.0:
                continue
            for i5, s5 in enumerate((1.0, -1.0)):
                idx = 4 * i1 + 2 * i5
                if not wanted & {idx, idx + 1}:
                    continue
                q5 = s5 * math.acos(arg5)
                n5, c5 = math.sin(q5), math.cos(q5)
                if abs(n5) < MIN_SIN_Q5:
                    continue
                # Joint 6: the base's y axis seen from the flange.
                q6 = math.atan2((-r01 * n1 + r11 * c1) / n5, (r00 * n1 - r10 * c1) / n5)
                c6, n6 = math.cos(q6), math.sin(q6)
                # Joints 2, 3: the planar 2R problem for p13 (frame 3's origin in frame 1);
                # x04: frame 4's x axis in frame 1's x-y plane, for joint 4.
                x04x = -n5 * (r02 * c1 + r12 * n1) - c5 * (
                    n6 * (r01 * c1 + r11 * n1) - c6 * (r00 * c1 + r10 * n1))
                x04y = c5 * (r20 * c6 - r21 * n6) - r22 * n5
                p13x = (d5 * (n6 * (r00 * c1 + r10 * n1) + c6 * (r01 * c1 + r11 * n1))
                        - d6 * (r02 * c1 + r12 * n1) + px * c1 + py * n1)
                p13y = pz - d1 - d6 * r22 + d5 * (r21 * c6 + r20 * n6)
                c3 = (p13x**2 + p13y**2 - a2**2 - a3**2) / (2 * a2 * a3)
                if abs(c3) > 1.0:
                    continue
                for k, s3 in enumerate((1.0, -1.0)):
                    if idx + k not in wanted:
                        continue
                    q3 = s3 * math.acos(c3)
                    n3 = math.sin(q3)
                    A, B = a2 + a3 * c3, a3 * n3
                    q2 = math.atan2(A * p13y - B * p13x, A * p13x + B * p13y)
                    c23, n23 = math.cos(q2 + q3), math.sin(q2 + q3)
                    q4 = math.atan2(c23 * x04y - n23 * x04x, x04x * c23 + x04y * n23)
                    q = np.array([q1, q2, q3, q4, q5, q6])
                    sols[idx + k] = np.mod(q + np.pi, 2 * np.pi) - np.pi
        return sols

    def ik(self, position: np.ndarray, rotation: np.ndarray, q_near: np.ndarray,
           *, max_jump: float | None = None) -> np.ndarray:
        """The IK solution nearest ``q_near`` (branch continuity), within the joint limits.

        Args:
            position: `3` flange position (world, m).
            rotation: `3 x 3` flange rotation (world <- flange).
            q_near: `6` the current joints; each angle is unwrapped to the value nearest it.
            max_jump: if given, the largest joint change allowed (rad); a larger one means
                the nearest branch is not the current one (a flip) and raises.

        Raises:
            RobotError: when no branch reaches the pose, naming the target.
        """
        q, _ = self.ik_nearest(position, rotation, q_near, max_jump=max_jump)
        return q

    def ik_nearest(self, position: np.ndarray, rotation: np.ndarray, q_near: np.ndarray,
                   *, max_jump: float | None = None,
                   branches: Sequence[int] | None = None) -> tuple[np.ndarray, int]:
        """As :meth:`ik`, also returning the branch (row of :meth:`ik_all`) chosen.

        Args:
            branches: choose only among these rows (all when None).
        """
        q_near = np.asarray(q_near, dtype=float)
        best, best_dist, best_branch = None, np.inf, -1
        for b, sol in enumerate(self.ik_all(position, rotation, branches)):
            if np.isnan(sol).any():
                continue
            q = wrap_near(sol, q_near, self.limits)
            if np.isnan(q).any():
                continue
            dist = float(np.max(np.abs(q - q_near)))
            if dist < best_dist:
                best, best_dist, best_branch = q, dist, b
        if best is None:
            raise RobotError(
                f"UR10 IK: flange pose at {np.round(position, 4).tolist()} (tool axis "
                f"{np.round(np.asarray(rotation)[:, 2], 3).tolist()}) is out of reach or "
                "wrist-singular for every branch"
            )
        if max_jump is not None and best_dist > max_jump:
            raise RobotError(
                f"UR10 IK: flange pose at {np.round(position, 4).tolist()} needs a joint "
                f"jump of {best_dist:.3f} rad > {max_jump} rad from the current branch"
            )
        return best, best_branch

    def ik_numeric(self, position: np.ndarray, rotation: np.ndarray,
                   q_init: np.ndarray | None = None, *, retries: int = 10,
                   pos_tol: float = 1e-5, rot_tol: float = 1e-4) -> np.ndarray:
        """Numerical IK with pytorch_kinematics' ``PseudoInverseIK`` (a cross-check).

        Raises:
            RobotError: when it does not converge.
        """
        T = pk.Transform3d(
            matrix=torch.as_tensor(pose_matrix(position, rotation), dtype=self.dtype)[None]
        )
        gen = torch.Generator().manual_seed(0)
        if q_init is None:
            lo, hi = (torch.as_tensor(self.limits[:, i], dtype=self.dtype) for i in (0, 1))
            starts = lo + (hi - lo) * torch.rand(retries, 6, dtype=self.dtype, generator=gen)
        else:
            q0 = torch.as_tensor(np.asarray(q_init, dtype=float), dtype=self.dtype)
            starts = q0.reshape(1, 6) + 0.05 * torch.randn(
                retries, 6, dtype=self.dtype, generator=gen
            )
            starts[0] = q0
        solver = pk.PseudoInverseIK(
            self.chain, max_iterations=200, retry_configs=starts,
            joint_limits=torch.as_tensor(self.limits, dtype=self.dtype),
            pos_tolerance=pos_tol, rot_tolerance=rot_tol, early_stopping_any_converged=True,
            lr=0.5,
        )
        sol = solver.solve(T)
        ok = sol.converged[0]
        if not bool(ok.any()):
            raise RobotError(
                f"numerical IK did not converge for the flange pose at "
                f"{np.round(position, 4).tolist()}"
            )
        return sol.solutions[0, int(torch.nonzero(ok)[0])].numpy().copy()

    def ik_branch(self, position: np.ndarray, rotation: np.ndarray, branch: int,
                  q_near: np.ndarray, *, max_jump: float | None = None) -> np.ndarray:
        """IK on one branch (a row of :meth:`ik_all`), unwrapped to be nearest ``q_near``.

        Raises:
            RobotError: if that branch does not reach the pose, or needs a joint jump
                larger than ``max_jump``.
        """
        sol = self.ik_all(position, rotation, (branch,))[branch]
        q = wrap_near(sol, np.asarray(q_near, dtype=float), self.limits)
        if np.isnan(q).any():
            raise RobotError(
                f"UR10 IK: flange pose at {np.round(position, 4).tolist()} is out of reach "
                f"on branch {branch} (or wrist-singular, or outside the joint limits)"
            )
        jump = float(np.max(np.abs(q - q_near)))
        if max_jump is not None and jump > max_jump:
            raise RobotError(
                f"UR10 IK: flange pose at {np.round(position, 4).tolist()} needs a joint "
                f"jump of {jump:.3f} rad > {max_jump} rad on branch {branch}"
            )
        return q

    # -- Cartesian paths ------------------------------------------------------------------

    def cartesian_path(self, start: np.ndarray, end: np.ndarray, rotation: np.ndarray,
                       q_start: np.ndarray, n: int = 51, max_step: float = 0.2,
                       branch: int | None = None) -> np.ndarray:
        """Joint configurations along a straight flange line with a fixed orientation.

        Args:
            start: `3` flange start position (world).
            end: `3` flange end position.
            rotation: `3 x 3` the flange's orientation throughout.
            q_start: `6` joints near the start (branch selection).
            n: number of samples, ends included.
            max_step: the largest joint change between samples (rad); a larger one is a
                branch flip or a singularity crossed, and raises.
            branch: stay on this IK branch (faster: one branch solved per sample); when
                None, each sample takes the solution nearest the previous one.

        Returns:
            `n x 6` joint angles, each continuous with the previous.

        Raises:
            RobotError: when a point is unreachable or the branch breaks.
        """
        q = np.asarray(q_start, dtype=float)
        out = np.empty((n, 6))
        for i, s in enumerate(np.linspace(0.0, 1.0, n)):
            p = (1 - s) * np.asarray(start) + s * np.asarray(end)
            jump = None if i == 0 else max_step
            if branch is None:
                q = self.ik(p, rotation, q, max_jump=jump)
            else:
                q = self.ik_branch(p, rotation, branch, q, max_jump=jump)
            out[i] = q
        return out


class ArmToolDriver:
    """Drives the flange through the arm's joints: the full robot's :class:`ToolDriver`.

    :meth:`reset` solves the closed-form IK on the branch nearest the current joint
    targets and remembers that branch; each :meth:`set_target` then solves that one branch
    only (an eighth of the work: actions call it at 333 Hz), continuous with the current
    targets, and sets the position servos' controls.

    Args:
        sim: the simulation holding the arm.
        kinematics: the arm's kinematics (same base pose as in the model).
        joints: the six joint names in the model.
        actuators: the six servo names.
        flange_body: the flange body's name.
        max_jump: the largest joint change one target may ask for (rad); larger means a
            branch flip and raises :class:`RobotError` (``reset`` allows any).
        branches: the IK branches :meth:`reset` may choose: by default the two elbow-up,
            shoulder-forward ones (:data:`WORKING_BRANCHES`); the others put the upper arm
            or the forearm into the table over much of the workspace.
    """

    #: Between two exact IK solves along a straight line, at most this far apart (m),
    #: joint targets are extrapolated linearly from the last two exact solutions; the
    #: step adapts between the bounds so that the extrapolation's error, measured at
    #: every exact solve, stays near EXTRAPOLATION_TOLERANCE (rad).
    EXTRAPOLATION_STEP = 5e-4
    MIN_EXTRAPOLATION_STEP = 2.5e-5
    EXTRAPOLATION_TOLERANCE = 1e-6

    def __init__(self, sim: Sim, kinematics: ArmKinematics, joints: Sequence[str],
                 actuators: Sequence[str], flange_body: str, max_jump: float = 0.5,
                 branches: Sequence[int] = WORKING_BRANCHES) -> None:
        self.sim = sim
        self.kinematics = kinematics
        m = sim.model
        self._qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in joints])
        self._dadr = np.array([m.jnt_dofadr[m.joint(j).id] for j in joints])
        self._act = np.array([m.actuator(a).id for a in actuators])
        self._flange = m.body(flange_body).id
        self.max_jump = max_jump
        self.branches = tuple(branches)
        self.branch: int | None = None
        self._last_target: tuple[np.ndarray, np.ndarray] | None = None
        # the last two exact solves (position, quaternion, joints), newest last
        self._solves: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._step = self.MIN_EXTRAPOLATION_STEP

    @property
    def q(self) -> np.ndarray:
        """`6` current joint angles."""
        return self.sim.data.qpos[self._qadr].copy()

    @property
    def q_target(self) -> np.ndarray:
        """`6` current servo targets."""
        return self.sim.data.ctrl[self._act].copy()

    def set_joints(self, q: np.ndarray, branch: int | None = None) -> None:
        """Place the arm at joint angles ``q`` at once, at rest, with servos holding them.

        Args:
            q: `6` joint angles.
            branch: the IK branch ``q`` lies on, for the following :meth:`set_target`
                calls; found by the nearest solution of the flange pose when omitted.
        """
        if branch is None:
            T = self.kinematics.fk_dh(np.asarray(q, dtype=float))
            _, branch = self.kinematics.ik_nearest(T[:3, 3], T[:3, :3], q)
        self.branch = branch
        self._last_target = None
        self._solves = []
        d = self.sim.data
        d.qpos[self._qadr] = q
        d.qvel[self._dadr] = 0.0
        d.ctrl[self._act] = q
        self.sim.forward()

    def command_joints(self, q: np.ndarray) -> None:
        """Set the servo targets to joint angles ``q`` (a joint-space path's sample)."""
        self.sim.data.ctrl[self._act] = q
        self._last_target = None
        self._solves = []

    def reset(self, position: np.ndarray, quat: np.ndarray) -> None:
        q, branch = self.kinematics.ik_nearest(
            np.asarray(position, dtype=float), quat_to_mat(quat), self.q_target,
            branches=self.branches,
        )
        self.set_joints(q, branch)

    def set_target(self, position: np.ndarray, quat: np.ndarray) -> None:
        p, qt = np.asarray(position, dtype=float), np.asarray(quat, dtype=float)
        last = self._last_target
        # Actions hold the wrist still for long phases (pressing, holding a lift) and
        # still command it at every tick: the same target needs no new IK solve.
        if last is not None and np.array_equal(p, last[0]) and np.array_equal(qt, last[1]):
            return
        q = self._extrapolate(p, qt)
        if q is not None:
            self.sim.data.ctrl[self._act] = q
            self._last_target = (p.copy(), qt.copy())
            return
        R = quat_to_mat(qt)
        if self.branch is None:
            q, self.branch = self.kinematics.ik_nearest(p, R, self.q_target,
                                                        max_jump=self.max_jump,
                                                        branches=self.branches)
        else:
            q = self.kinematics.ik_branch(p, R, self.branch, self.q_target,
                                          max_jump=self.max_jump)
        self.sim.data.ctrl[self._act] = q
        self._last_target = (p.copy(), qt.copy())
        self._adapt_step(p, qt, q)
        self._solves = [*self._solves[-1:], (p.copy(), qt.copy(), q.copy())]

    def _adapt_step(self, p: np.ndarray, qt: np.ndarray, q: np.ndarray) -> None:
        """Shrink the extrapolation step where it erred by more than the tolerance at
        this exact solve (curved joint paths, near singularities), grow it where the
        error was far below."""
        predicted = self._extrapolate(p, qt, limit=np.inf)
        if predicted is None:
            self._step = self.MIN_EXTRAPOLATION_STEP
            return
        error = float(np.max(np.abs(predicted - q)))
        if error > self.EXTRAPOLATION_TOLERANCE:
            self._step = max(self._step / 2, self.MIN_EXTRAPOLATION_STEP)
        elif error < self.EXTRAPOLATION_TOLERANCE / 4:
            self._step = min(self._step * 2, self.EXTRAPOLATION_STEP)

    def _extrapolate(self, p: np.ndarray, qt: np.ndarray, limit: float | None = None
                     ) -> np.ndarray | None:
        """Joint targets for ``p`` by linear extrapolation, or None to solve exactly.

        Along a straight line with a fixed orientation (a slide, a lift, a probe's
        approach) the joint path is smooth; continuing the line through the last two
        exact solutions for a short step errs by about step^2 x curvature, kept near
        :attr:`EXTRAPOLATION_TOLERANCE` (1e-6 rad, about a micrometre at the
        fingertip) by the adaptive step, and saves the IK at most ticks.

        Args:
            p, qt: the target position and quaternion.
            limit: the largest step (m); the current adaptive step by default.
        """
        if len(self._solves) < 2:
            return None
        (p0, qt0, q0), (p1, qt1, q1) = self._solves
        if not (np.array_equal(qt, qt1) and np.array_equal(qt0, qt1)):
            return None
        v, w = p1 - p0, p - p1
        vv = float(v @ v)
        ww = float(w @ w)
        step = self._step if limit is None else limit
        if vv < 1e-16 or ww > step * step:
            return None
        s = float(w @ v) / vv
        # only forward along the same line
        if s <= 0 or ww - s * s * vv > 1e-18:
            return None
        return q1 + s * (q1 - q0)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.sim.data
        return d.xpos[self._flange].copy(), d.xquat[self._flange].copy()
