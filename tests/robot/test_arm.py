"""Tests of the UR10 model built with MjSpec."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tactgp.errors import ConfigError
from tactgp.robot import arm


@pytest.fixture(scope="module")
def model():
    spec, handles = arm.arm_spec()
    spec.option.timestep = 0.0005
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return spec.compile(), handles


def test_structure_names_masses_limits(model):
    m, h = model
    assert m.njnt == 6 and m.nu == 6
    for k, name in enumerate(h.joints):
        j = m.joint(name)
        assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_allclose(j.range, arm.JOINT_LIMITS[k])
    masses = [m.body(b).mass[0] for b in h.link_bodies]
    np.testing.assert_allclose(masses, arm.LINK_MASSES)
    assert m.body(h.flange_body).id > 0 and m.site(h.flange_site).id >= 0
    # Gravity is compensated on every moving arm body.
    assert all(m.body_gravcomp[m.body(b).id] == 1.0 for b in h.link_bodies)


def test_zero_pose_matches_dh_reach(model):
    m, h = model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    base = np.asarray(arm.BASE_POSITION)
    flange = d.site(h.flange_site).xpos
    # DH zero pose: flange at (a2 + a3, -(d4 + d6), d1 - d5) in the base frame.
    horiz = np.hypot(*(flange[:2] - base[:2]))
    np.testing.assert_allclose(
        horiz, np.hypot(arm.DH_A[1] + arm.DH_A[2], arm.DH_D[3] + arm.DH_D[5]), atol=1e-9
    )
    np.testing.assert_allclose(flange[2], arm.DH_D[0] - arm.DH_D[4], atol=1e-9)


def test_servos_hold_and_track(model):
    m, _ = model
    d = mujoco.MjData(m)
    q0 = np.asarray(arm.HOME_QPOS)
    d.qpos[:] = q0
    d.ctrl[:] = q0
    for _ in range(400):
        mujoco.mj_step(m, d)
    np.testing.assert_allclose(d.qpos, q0, atol=1e-6)
    d.ctrl[:] = q0 + 0.05
    for _ in range(1000):
        mujoco.mj_step(m, d)
    np.testing.assert_allclose(d.qpos, q0 + 0.05, atol=1e-3)


def test_arm_links_do_not_collide_with_each_other(model):
    m, _ = model
    arm_geoms = np.flatnonzero(m.geom_contype == arm.ARM_CONTYPE)
    assert len(arm_geoms) == 7
    for a in arm_geoms:
        for b in arm_geoms:
            assert not (m.geom_contype[a] & m.geom_conaffinity[b])


def test_bad_base_raises():
    with pytest.raises(ConfigError, match="nan"):
        arm.arm_spec(position=(0.0, float("nan"), 0.0))
