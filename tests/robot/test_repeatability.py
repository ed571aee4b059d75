"""The arm's repeatability (tactgp/robot/repeatability.py) and the profiles that set it."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import ConfigError, InvalidInputError
from tactgp.robot import profile as profile_mod
from tactgp.robot.repeatability import RP_PER_SIGMA, RepeatableTool, visit_offset
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene


def test_rp_per_sigma_is_iso_9283s_rp_of_an_isotropic_gaussian():
    # ISO 9283: RP = mean distance from the barycentre + 3 standard deviations of it
    x = np.random.default_rng(0).normal(size=(400_000, 3))
    d = np.linalg.norm(x - x.mean(axis=0), axis=1)
    assert RP_PER_SIGMA == pytest.approx(d.mean() + 3 * d.std(), rel=3e-3)


def test_each_visit_lands_off_the_commanded_pose_and_the_robot_does_not_know():
    rp = 0.001  # exaggerated so the servos' own error is negligible beside it
    robot = TactileRobot(Scene([PlacedObject("wood_block", (0.32, 0.5), 1.6)]), seed=3,
                         arm_repeatability=rp)
    tool = robot.world.tool
    assert isinstance(tool, RepeatableTool)
    home, quat = tool.pose()
    target = home + np.array([0.0, 0.0, -0.05])
    offsets, believed = [], []
    for _ in range(40):
        tool.reset(target, quat)
        true = tool.inner.pose()[0]
        offsets.append(true - target)
        believed.append(tool.pose()[0] - target)
    offsets = np.array(offsets)
    np.testing.assert_allclose(believed, 0.0, atol=1e-7)
    # every visit its own draw, their spread that of RP
    assert len({tuple(np.round(o, 9)) for o in offsets}) == 40
    sigma = np.std(offsets, axis=0).mean()
    assert sigma == pytest.approx(rp / RP_PER_SIGMA, rel=0.3)


def test_no_repeatability_is_the_inner_driver():
    robot = TactileRobot(Scene([PlacedObject("wood_block", (0.32, 0.5), 1.6)]), seed=3)
    assert not isinstance(robot.world.tool, RepeatableTool)
    with pytest.raises(InvalidInputError, match=r"repeatability must be .* got -0.1"):
        RepeatableTool(robot.world.tool, -0.1)


def test_the_profiles_arm(tmp_path, monkeypatch):
    assert profile_mod.load_profile("ideal").arm_repeatability == 0.0
    assert profile_mod.load_profile("realistic").arm_repeatability == pytest.approx(1e-4)
    (tmp_path / "bad.yaml").write_text("arm:\n  repeatability: -1\n")
    (tmp_path / "odd.yaml").write_text("arm:\n  speed: 1\n")
    monkeypatch.setattr(profile_mod, "PROFILE_DIR", tmp_path)
    with pytest.raises(ConfigError, match=r"arm\.repeatability must be a distance >= 0 .* -1"):
        profile_mod.load_profile("bad")
    with pytest.raises(ConfigError, match=r"unknown settings \['speed'\]"):
        profile_mod.load_profile("odd")


def _first_probe(rp: float, seed: int):
    robot = TactileRobot(Scene([PlacedObject("glass_block", (0.3, 0.5), 0.0)]), seed=seed,
                         arm_repeatability=rp)
    sig = robot.probe("X+", np.array([0.5, 0.03]), mode="dynamic")
    assert sig.contact is not None and sig.finger == "A"
    return sig, visit_offset(robot.world.tool)


def test_a_probe_lands_off_by_the_visits_offset_and_reports_where_it_commanded():
    """Behind the repeatability wrapper the dynamic probe drives the arm along its joint
    path shifted by the visit's offset, with the servos' feed-forward, and reports the
    contact where its encoders put it (the commanded line): on the line to within 0.05 mm
    across it (solved tick by tick through the wrapper, without the feed-forward, the
    leading point sagged 0.17 mm), and along it off the true face by minus the offset (an
    arm that is 0.4 mm further along meets the face 0.4 mm earlier on its own line). The
    reference is the same probe without repeatability."""
    rp = 0.002  # exaggerated: offsets of tenths of a millimetre
    face = _first_probe(0.0, 3)[0].contact
    along = []
    for seed in (3, 5, 6):
        sig, off = _first_probe(rp, seed)
        across = (sig.contact - sig.start)[1:]  # y and z: across the X+ line
        assert np.all(np.abs(across) < 5e-5), (across, off)
        assert sig.contact[0] - face[0] == pytest.approx(-off[0], abs=8e-5), off
        along.append(abs(off[0]))
    assert max(along) > 3e-4  # the offsets are large beside the tolerance
