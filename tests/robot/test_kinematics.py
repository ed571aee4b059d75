"""Tests of the UR10 kinematics: pytorch_kinematics vs MuJoCo, closed-form IK, paths."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import pytorch_kinematics as pk
import pytorch_kinematics.mjcf as pk_mjcf
import torch

from tactgp.errors import RobotError
from tactgp.robot import arm
from tactgp.robot.kinematics import (
    ArmKinematics,
    ArmToolDriver,
    mat_to_quat,
    patch_joint_type_map,
    quat_to_mat,
)


@pytest.fixture(scope="module")
def kin():
    return ArmKinematics()


@pytest.fixture(scope="module")
def mj():
    spec, handles = arm.arm_spec()
    m = spec.compile()
    return m, mujoco.MjData(m), handles


def _random_q(rng, n):
    q = rng.uniform(-np.pi, np.pi, size=(n, 6))
    q[:, 2] = rng.uniform(-3.0, 3.0, size=n)
    return q


def test_joint_type_map_shim_is_needed_and_applied():
    # Pins the pytorch_kinematics 0.10.0 / mujoco >= 3.12 incompatibility: the map's keys
    # are re-keyed by int, and a model's joint type (an np.int32) then finds its entry.
    patch_joint_type_map()
    assert all(type(k) is int for k in pk_mjcf.JOINT_TYPE_MAP)
    assert pk_mjcf.JOINT_TYPE_MAP[np.int32(mujoco.mjtJoint.mjJNT_HINGE)] == "revolute"
    enum_keyed = {mujoco.mjtJoint.mjJNT_HINGE: "revolute"}
    with pytest.raises(KeyError):
        enum_keyed[np.int32(3)]
    spec, h = arm.arm_spec()
    chain = pk.build_serial_chain_from_mjcf(spec.to_xml(), h.flange_site)
    assert len(chain.get_joint_parameter_names()) == 6


def test_fk_matches_mujoco_sites(kin, mj):
    m, d, h = mj
    qs = _random_q(np.random.default_rng(0), 50)
    pos, rot = kin.fk(qs)
    assert pos.dtype == torch.float64
    for i, q in enumerate(qs):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        site = d.site(h.flange_site)
        np.testing.assert_allclose(pos[i].numpy(), site.xpos, atol=1e-6)
        np.testing.assert_allclose(rot[i].numpy(), site.xmat.reshape(3, 3), atol=1e-6)
        T = kin.fk_dh(q)
        np.testing.assert_allclose(T[:3, 3], site.xpos, atol=1e-9)
        np.testing.assert_allclose(T[:3, :3], site.xmat.reshape(3, 3), atol=1e-9)


def test_fk_batched_equals_loop(kin):
    qs = _random_q(np.random.default_rng(1), 8)
    pos, rot = kin.fk(qs)
    for i, q in enumerate(qs):
        p1, r1 = kin.fk(q)
        torch.testing.assert_close(pos[i], p1[0])
        torch.testing.assert_close(rot[i], r1[0])


def test_jacobian_matches_finite_differences(kin, mj):
    m, d, h = mj
    q = _random_q(np.random.default_rng(2), 1)[0]
    J = kin.jacobian(q)[0].numpy()
    eps = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = eps
        p_plus = kin.fk_dh(q + dq)[:3, 3]
        p_minus = kin.fk_dh(q - dq)[:3, 3]
        np.testing.assert_allclose(J[:3, j], (p_plus - p_minus) / (2 * eps), atol=1e-7)
    # And against MuJoCo's own site Jacobian.
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    jp = np.zeros((3, m.nv))
    jr = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site(h.flange_site).id)
    np.testing.assert_allclose(J[:3], jp, atol=1e-6)
    np.testing.assert_allclose(J[3:], jr, atol=1e-6)


def test_closed_form_ik_round_trip_all_branches(kin):
    rng = np.random.default_rng(3)
    found = 0
    for q in _random_q(rng, 200):
        if abs(np.sin(q[4])) < 0.1:
            continue
        T = kin.fk_dh(q)
        sols = kin.ik_all(T[:3, 3], T[:3, :3])
        valid = sols[~np.isnan(sols).any(axis=1)]
        assert len(valid) >= 1
        for s in valid:
            np.testing.assert_allclose(kin.fk_dh(s), T, atol=1e-9)
        # The original configuration is one of the branches.
        diff = np.abs(np.mod(valid - q + np.pi, 2 * np.pi) - np.pi).max(axis=1)
        assert diff.min() < 1e-7
        found += 1
    assert found > 150


def test_ik_nearest_branch_and_numeric_agree(kin):
    q = np.array([0.1, -1.8, 1.7, -1.5, -1.57, 0.3])
    T = kin.fk_dh(q)
    np.testing.assert_allclose(kin.ik(T[:3, 3], T[:3, :3], q + 0.05), q, atol=1e-9)
    qn = kin.ik_numeric(T[:3, 3], T[:3, :3], q + 0.2)
    np.testing.assert_allclose(kin.fk_dh(qn)[:3, 3], T[:3, 3], atol=1e-5)
    # The numerical solution is one of the closed form's branches.
    sols = kin.ik_all(T[:3, 3], T[:3, :3])
    diff = np.abs(np.mod(sols - qn + np.pi, 2 * np.pi) - np.pi).max(axis=1)
    assert np.nanmin(diff) < 1e-4


def test_unreachable_target_raises_naming_it(kin):
    R = np.diag([1.0, -1.0, -1.0])
    with pytest.raises(RobotError, match=r"3\.0"):
        kin.ik(np.array([3.0, 0.5, 0.2]), R, np.asarray(arm.HOME_QPOS))
    with pytest.raises(RobotError):
        kin.ik_numeric(np.array([3.0, 0.5, 0.2]), R, retries=2)


def test_cartesian_path_is_straight_and_continuous(kin):
    R = np.diag([1.0, -1.0, -1.0])
    start, end = np.array([0.1, 0.3, 0.25]), np.array([0.5, 0.3, 0.25])
    q0 = kin.ik(start, R, np.asarray(arm.HOME_QPOS))
    path = kin.cartesian_path(start, end, R, q0, n=41)
    assert np.abs(np.diff(path, axis=0)).max() < 0.2
    for i, q in enumerate(path):
        T = kin.fk_dh(q)
        np.testing.assert_allclose(T[:3, 3], start + (end - start) * i / 40, atol=1e-9)
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-9)


def test_quaternion_helpers_round_trip():
    q = np.array([0.5, 0.5, -0.5, 0.5])
    np.testing.assert_allclose(mat_to_quat(quat_to_mat(q)), q, atol=1e-12)


def test_tool_driver_extrapolation_matches_exact_ik_along_lines(monkeypatch):
    from tactgp.robot.world import build_world, home_wrist_pose

    world = build_world(None)
    tool, kin = world.tool, world.tool.kinematics
    pos, quat = home_wrist_pose(world.workspace)
    tool.reset(pos, quat)
    R = quat_to_mat(quat)
    exact_ik = kin.ik_branch
    solves = []
    monkeypatch.setattr(kin, "ik_branch", lambda *a, **k: solves.append(1) or exact_ik(*a, **k))
    # a 30 mm vertical line in 0.03 mm ticks (a slide), then a turn onto a horizontal line
    tick = 0.03e-3
    path = [pos + np.array([0, 0, tick * i]) for i in range(1000)]
    path += [path[-1] + np.array([tick * i, 0, 0]) for i in range(1, 200)]
    for p in path:
        tool.set_target(p, quat)
        # the adaptive step keeps the error near 1e-6 rad (about 1 um at the fingertip,
        # far below the servos' tracking error)
        np.testing.assert_allclose(tool.q_target, exact_ik(p, R, tool.branch, tool.q_target),
                                   rtol=0, atol=3e-6)
    # at most one exact solve per 0.5 mm of travel, and far fewer than ticks
    travel = tick * (len(path) - 1)
    assert travel / ArmToolDriver.EXTRAPOLATION_STEP <= len(solves) < 0.3 * len(path)
