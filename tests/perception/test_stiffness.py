"""Tests of tactgp.perception.stiffness: the press feature S."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import InvalidInputError
from tactgp.perception import stiffness
from tactgp.robot import actions
from tactgp.robot.sensors import SensorModel
from tactgp.robot.signals import ActionSignals
from tests.robot.hand_world import build_hand_world, make_object

RATE = 1000.0 / 3.0
#: Phases as tactgp.robot.actions.press records them (sample index ranges).
PHASES = {
    "contact": (0, 50),
    "settle": (50, 117),
    "before": (117, 184),
    "press": (184, 284),
    "after": (284, 351),
    "release": (351, 400),
}
#: Force vectors (sensor frame, N) at light contact and after the extra counts.
BEFORE = np.array([[0.1, 0.0, 0.4], [0.0, 0.3, 0.4], [0.0, 0.0, 0.25]])
AFTER = np.array([[0.3, 0.0, 2.4], [0.0, 0.5, 1.2], [0.0, 0.0, 1.0]])


def _press_signals(before=BEFORE, after=AFTER, noise: float = 0.0, seed: int = 0):
    """Forces at ``before`` in the last 40 samples of "before", ``after`` in "after"'s
    last 40, and at other levels elsewhere (which the windows must ignore)."""
    t = PHASES["release"][1]
    forces = np.zeros((3, 3, t))
    forces[..., : PHASES["before"][1]] = 5.0  # the closing overshoot, outside the window
    forces[..., PHASES["before"][1] - 40 : PHASES["before"][1]] = before[..., None]
    forces[..., PHASES["press"][0] : PHASES["after"][1] - 40] = 9.0
    forces[..., PHASES["after"][1] - 40 : PHASES["after"][1]] = after[..., None]
    forces += noise * np.random.default_rng(seed).standard_normal(forces.shape)
    return ActionSignals(
        kind="press",
        time=np.arange(t) / RATE,
        forces=forces,
        tip_positions=np.zeros((3, 3, t)),
        tip_rotations=np.broadcast_to(np.eye(3)[None, :, :, None], (3, 3, 3, t)),
        phases=dict(PHASES),
    )


def test_force_changes_and_feature_are_exact_on_known_levels():
    # |f| before: 0.41231, 0.5, 0.25; after: 2.41868, 1.3, 1.0 (window 0.1 s = 33 samples).
    expected = np.linalg.norm(AFTER, axis=1) - np.linalg.norm(BEFORE, axis=1)
    changes = stiffness.press_force_changes(_press_signals())
    assert list(changes) == ["A", "B", "C"]
    np.testing.assert_allclose(list(changes.values()), expected, rtol=1e-14)
    assert stiffness.stiffness_feature(_press_signals()) == pytest.approx(
        expected.mean(), rel=1e-14
    )


def test_fingers_not_in_contact_are_excluded():
    before, after = BEFORE.copy(), AFTER.copy()
    before[2] = [0.0, 0.03, 0.05]  # C: |f| = 0.058 N <= 0.1 N, only noise level
    after[2] = [0.0, 0.0, 0.07]
    changes = stiffness.press_force_changes(_press_signals(before, after))
    assert list(changes) == ["A", "B"]
    expected = np.linalg.norm(AFTER[:2], axis=1) - np.linalg.norm(BEFORE[:2], axis=1)
    assert stiffness.stiffness_feature(_press_signals(before, after)) == pytest.approx(
        expected.mean(), rel=1e-14
    )


def test_window_averaging_is_robust_to_sensor_noise():
    """0.02 N noise per axis: the 33-sample means leave about 0.005 N on each |f_res|."""
    exact = stiffness.stiffness_feature(_press_signals())
    values = [stiffness.stiffness_feature(_press_signals(noise=0.02, seed=s)) for s in range(20)]
    assert abs(np.mean(values) - exact) < 0.003
    assert np.std(values) < 0.005


def test_bad_inputs_name_the_value():
    sig = _press_signals()
    del sig.phases["after"]
    with pytest.raises(InvalidInputError, match="no phase 'after'"):
        stiffness.stiffness_feature(sig)
    with pytest.raises(InvalidInputError, match=r"'before' has 67 samples, at least 100"):
        stiffness.stiffness_feature(_press_signals(), window=0.3)
    with pytest.raises(InvalidInputError, match="no finger is in contact"):
        stiffness.stiffness_feature(_press_signals(before=np.zeros((3, 3))))
    sig = _press_signals()
    sig.forces[0, 1, 130] = np.inf
    with pytest.raises(InvalidInputError, match=r"signals.forces\[0, 1, 130\] = inf"):
        stiffness.stiffness_feature(sig)
    sig = _press_signals()
    sig.kind = "lift"
    with pytest.raises(InvalidInputError, match="kind 'lift'"):
        stiffness.stiffness_feature(sig)
    with pytest.raises(InvalidInputError, match="window must be positive, got 0"):
        stiffness.stiffness_feature(_press_signals(), window=0)


def test_feature_of_simulated_presses_orders_the_pad_stiffness():
    """Real presses (tests/robot/hand_world.py) on pads of 1000, 2000 and 4000 N/m."""
    features = []
    for k in (1000.0, 2000.0, 4000.0):
        w = build_hand_world(make_object(stiffness=k))
        sig = actions.press(w.sim, w.tool, w.hand, SensorModel(seed=2), w.estimate())
        changes = stiffness.press_force_changes(sig)
        assert list(changes) == ["A", "B", "C"]
        features.append(stiffness.stiffness_feature(sig))
    assert np.all(np.diff(features) > 0.5), features
