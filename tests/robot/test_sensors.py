"""Tests of the OptoForce sensor model: noise, bias, saturation, rate, recording."""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import ConfigError
from tactgp.robot import actions
from tactgp.robot.sensors import SensorConfig, SensorModel, SensorRecorder
from tests.robot.hand_world import build_hand_world


def _samples(model: SensorModel, true: np.ndarray, n: int) -> np.ndarray:
    return np.stack([model.read(true) for _ in range(n)])


def test_noise_is_gaussian_with_the_configured_sigma():
    true = np.array([[0.1, -0.2, 3.0]] * 3)
    out = _samples(SensorModel(SensorConfig(noise_std=0.05), seed=3), true, 20000)
    err = out - true
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=0.003)
    np.testing.assert_allclose(err.std(axis=0), 0.05, rtol=0.03)
    # Independent across axes and fingers.
    flat = err.reshape(len(err), -1)
    corr = np.corrcoef(flat.T) - np.eye(9)
    assert np.abs(corr).max() < 0.05


def test_bias_is_added_per_finger():
    bias = np.array([[0.1, 0.0, 0.5], [0.0, 0.0, 0.0], [-0.2, 0.3, 0.0]])
    model = SensorModel(SensorConfig(noise_std=0.0, bias=bias))
    np.testing.assert_allclose(model.read(np.zeros((3, 3))), bias)


def test_saturation_at_the_range():
    model = SensorModel(SensorConfig(noise_std=0.0))
    true = np.array([[25.0, -30.0, 55.0], [5.0, 5.0, -45.0], [19.0, -19.0, 39.0]])
    expected = np.array([[20.0, -20.0, 40.0], [5.0, 5.0, -40.0], [19.0, -19.0, 39.0]])
    np.testing.assert_allclose(model.read(true), expected)


def test_same_seed_same_samples():
    true = np.ones((3, 3))
    a = _samples(SensorModel(seed=7), true, 50)
    b = _samples(SensorModel(seed=7), true, 50)
    c = _samples(SensorModel(seed=8), true, 50)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_rate_is_a_whole_number_of_steps():
    model = SensorModel()
    assert model.decimation(0.0005) == 6
    assert model.sample_rate(0.0005) == pytest.approx(1000.0 / 3.0)
    assert abs(model.sample_rate(0.0005) - 333.0) / 333.0 < 0.0011  # 0.1 % fast
    with pytest.raises(ConfigError, match="cannot sample at 333"):
        model.decimation(0.0007)


@pytest.mark.parametrize(
    "bad",
    [{"noise_std": -1.0}, {"normal_range": 0.0}, {"rate_hz": 0.0}, {"bias": (1.0, 2.0)}],
)
def test_bad_config_is_refused(bad):
    with pytest.raises(ConfigError):
        SensorConfig(**bad)


def test_recorder_samples_evenly_at_333_hz_with_poses():
    w = build_hand_world()
    sig = actions.press(w.sim, w.tool, w.hand, SensorModel(seed=0), w.estimate())
    dt = np.diff(sig.time)
    np.testing.assert_allclose(dt, 6 * w.sim.timestep, rtol=0, atol=1e-9)
    t = sig.forces.shape[-1]
    assert sig.tip_positions.shape == (3, 3, t)
    assert sig.tip_rotations.shape == (3, 3, 3, t)
    # Rotations are proper and world forces are the sensor forces rotated.
    r = sig.tip_rotations[..., t // 2]
    eye = np.broadcast_to(np.eye(3), r.shape)
    np.testing.assert_allclose(np.einsum("fji,fjk->fik", r, r), eye, atol=1e-9)
    np.testing.assert_allclose(
        sig.world_forces[..., t // 2], np.einsum("fij,fj->fi", r, sig.forces[..., t // 2])
    )


def test_recorder_phases_cover_samples_in_order():
    w = build_hand_world()
    rec = SensorRecorder(w.sim, w.hand, SensorModel())
    rec.mark("one")
    for _ in range(3):
        w.sim.step(6)
        rec.sample()
    rec.mark("two")
    w.sim.step(6)
    rec.sample()
    sig = rec.signals("press")
    assert sig.phases == {"one": (0, 3), "two": (3, 4)}
    assert sig.forces.shape == (3, 3, 4)
