"""The Gymnasium exploration environment (tactgp.envs): API, seeding, probes, target, loss,
and the Algorithm-1 policy driven through it."""

from __future__ import annotations

import importlib
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
ap_gym = pytest.importorskip("ap_gym")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import tactgp.envs  # noqa: E402
from tactgp.config import compose_config  # noqa: E402
from tactgp.envs.exploration import OccupancyMapLoss, TactileExplorationEnv  # noqa: E402
from tactgp.envs.policies import ExplorationPolicy, split_budget  # noqa: E402
from tactgp.errors import (  # noqa: E402
    ConfigError,
    InvalidInputError,
    RobotError,
    SceneError,
)
from tactgp.robot.objects import load_catalogue  # noqa: E402
from tactgp.robot.robot import TactileRobot  # noqa: E402
from tactgp.robot.scene import PlacedObject, Scene, generate_scene  # noqa: E402
from tactgp.tasks.explore import explore, localise_exploration  # noqa: E402

ENV_ID = "tactgp/TactileExploration-v0"
# glass_block: 0.12 x 0.05 x 0.07 m. Centred at y = 0.503 so that its long faces
# (y = 0.478, 0.528) fall between the 10 mm map's cell centres (x.xx5).
GLASS = Scene([PlacedObject("glass_block", (0.3, 0.503), 0.0)])
# The checker's only complaint: ap_gym's logit prediction space is unbounded by design.
UNBOUNDED = "A Box action space m"


def blind(env) -> np.ndarray:
    return np.zeros(env.unwrapped.map_shape, dtype=np.float32)


def probe(env, direction: str, candidate) -> tuple:
    u = env.unwrapped
    i = int(np.flatnonzero(np.all(np.isclose(u.candidates(direction), candidate), axis=1))[0])
    return env.step({"action": u.encode_action(direction, i), "prediction": blind(env)})


def test_registered_id_makes_the_env_and_ap_gym_sees_it() -> None:
    assert ENV_ID in gym.registry
    env = ap_gym.ensure_active_perception_env(gym.make(ENV_ID, budget=5))
    assert isinstance(env.unwrapped, TactileExplorationEnv)
    assert env.inner_action_space == gym.spaces.Discrete(328)
    assert env.prediction_space.shape == (64, 100)
    assert env.prediction_target_space == gym.spaces.MultiBinary((64, 100))


def test_check_env_passes() -> None:
    env = gym.make(ENV_ID, budget=10)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    others = [str(w.message) for w in caught if UNBOUNDED not in str(w.message)]
    assert others == []
    assert len(caught) == 2  # the unbounded logits' minimum and maximum


@pytest.mark.slow
def test_check_env_passes_with_dynamic_probes_and_force_trace() -> None:
    env = gym.make(ENV_ID, budget=4, probe_mode="dynamic", force_trace=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught if UNBOUNDED not in str(w.message)] == []


def test_action_layout() -> None:
    env = TactileExplorationEnv(budget=2)
    assert env.n_actions == 328
    assert env.action_offsets == {"X+": 0, "Y-": 100, "X-": 164, "Y+": 264}
    seen = set()
    for a in range(env.n_actions):
        d, i, c = env.decode_action(a)
        np.testing.assert_array_equal(c, env.workspace.candidates(d)[i])
        assert env.encode_action(d, i) == a
        seen.add((d, i))
    assert len(seen) == 328
    assert env.decode_action(np.int64(100))[:2] == ("Y-", 0)
    assert env.decode_action(327)[:2] == ("Y+", 63)
    with pytest.raises(InvalidInputError, match="328"):
        env.decode_action(328)
    with pytest.raises(InvalidInputError, match="-1"):
        env.decode_action(-1)
    with pytest.raises(InvalidInputError, match=r"\[0, 64\)"):
        env.encode_action("Y-", 64)
    with pytest.raises(ConfigError, match="'Z\\+'"):
        env.encode_action("Z+", 0)


def test_seeded_reset_gives_the_scene_of_that_seed_and_the_same_observations() -> None:
    actions = [0, 37, 101, 170, 263, 300, 5]

    def run(seed: int):
        env = TactileExplorationEnv(budget=len(actions))
        obs, info = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            out.append(env.step({"action": a, "prediction": blind(env)})[0])
        return env.scene, info, out

    scene_a, info_a, obs_a = run(3)
    scene_b, _, obs_b = run(3)
    scene_c, _, obs_c = run(4)
    assert info_a == {"scene_seed": 3}
    assert scene_a == scene_b == generate_scene(load_catalogue(), 5, 3)
    assert scene_c != scene_a
    for a, b in zip(obs_a, obs_b):
        assert a.keys() == b.keys()
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])
    assert sum(int(o["contact"]) for o in obs_a[1:]) >= 1  # the comparison is not all misses
    assert any(not np.array_equal(a["point"], c["point"]) for a, c in zip(obs_a, obs_c))


def test_unseeded_resets_draw_new_reproducible_scenes() -> None:
    env = TactileExplorationEnv(budget=2)
    env.reset(seed=11)
    first = env.scene
    _, info = env.reset()
    second, seed2 = env.scene, info["scene_seed"]
    env.reset(seed=11)
    env.reset()
    assert env.scene == second and env.scene != first
    assert seed2 is not None and seed2 != 11


# (direction, candidate, true depth to the glass block's face along the probe line, the
# contact point): geometric faces as in tests/robot/test_probe.py.
FACES = [
    ("X+", (0.5, 0.03), 0.3 - 0.06, (0.24, 0.5, 0.03)),
    ("Y-", (0.3, 0.045), 1.0 - (0.503 + 0.025), (0.3, 0.528, 0.045)),
    ("X-", (0.5, 0.06), 0.64 - (0.3 + 0.06), (0.36, 0.5, 0.06)),
]


@pytest.mark.parametrize("direction, candidate, depth, point", FACES)
def test_probe_known_to_hit_returns_the_contact_on_the_face(direction, candidate, depth,
                                                            point) -> None:
    env = TactileExplorationEnv(GLASS, budget=3)
    env.reset(seed=0)
    obs, _, terminated, truncated, info = probe(env, direction, candidate)
    assert obs["contact"] == 1
    assert obs["depth"][0] == pytest.approx(depth, abs=1e-6)
    np.testing.assert_allclose(obs["point"], point, atol=1e-6)
    np.testing.assert_allclose(obs["start"] + obs["depth"][0]
                               * env.workspace.direction_vector(direction), obs["point"],
                               atol=1e-12)
    assert obs["direction"] == ["X+", "Y-", "X-", "Y+"].index(direction)
    assert obs["n_probes"] == 1 and info["n_probes"] == 1 and info["direction"] == direction
    assert obs in env.observation_space
    assert (terminated, truncated) == (False, False)


def test_probe_that_misses_travels_the_whole_width() -> None:
    env = TactileExplorationEnv(GLASS, budget=3)
    env.reset()
    obs, *_ = probe(env, "X+", (0.9, 0.015))
    assert obs["contact"] == 0
    assert obs["depth"][0] == pytest.approx(0.64)
    np.testing.assert_allclose(obs["point"], [0.64, 0.9, 0.015])


def test_dynamic_probe_returns_the_contact_and_finger_a_force_trace() -> None:
    env = TactileExplorationEnv(budget=2, probe_mode="dynamic", force_trace=True)
    obs0, _ = env.reset(seed=0, options={"scene": GLASS})
    assert obs0["force_trace"].shape == (0, 4) and obs0 in env.observation_space
    obs, *_ = probe(env, "X+", (0.5, 0.03))
    assert obs["contact"] == 1
    assert abs(obs["depth"][0] - 0.24) < 2e-3  # the dynamic probe's 2 mm (test_probe.py)
    t, forces = obs["force_trace"][:, 0], obs["force_trace"][:, 1:]
    f = np.linalg.norm(forces, axis=1)
    assert len(f) > 100
    first = int(np.argmax(f > 0.5))  # contact at the first sample over delta = 0.5 N
    assert first > 0 and np.all(f[:first] <= 0.5)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    # 333 Hz samples
    assert np.median(np.diff(t)) == pytest.approx(1 / 333, rel=0.02)
    assert obs in env.observation_space


def test_budget_truncates_and_then_step_refuses() -> None:
    env = TactileExplorationEnv(budget=3)
    with pytest.raises(RobotError, match="reset"):
        env.step({"action": 0, "prediction": blind(env)})
    env.reset(seed=1)
    flags = [env.step({"action": a, "prediction": blind(env)})[2:4] for a in (0, 1, 2)]
    assert flags == [(False, False), (False, False), (False, True)]
    with pytest.raises(RobotError, match="budget of 3 probes"):
        env.step({"action": 3, "prediction": blind(env)})
    env.reset(seed=1)
    assert env.step({"action": 0, "prediction": blind(env)})[3] is False


def test_target_map_and_loss() -> None:
    env = TactileExplorationEnv(GLASS, budget=3)
    env.reset(seed=0)
    target = env.true_map()
    # 0.12 x 0.05 m in 10 mm cells: 12 x 5 cells, x in [0.24, 0.36], y in [0.478, 0.528].
    assert target.sum() == 60
    ii, jj = np.nonzero(target)
    assert (ii.min(), ii.max(), jj.min(), jj.max()) == (24, 35, 48, 52)
    # blind (all logits 0): normalised loss 1, reward -1; the true boxes at confidence 4:
    # log(1 + e^-4) / log 2 in every cell.
    _, reward, _, _, info = env.step({"action": 0, "prediction": blind(env)})
    np.testing.assert_array_equal(info["prediction"]["target"], target)
    assert info["prediction"]["loss"] == pytest.approx(1.0)
    assert reward == pytest.approx(-1.0) and info["base_reward"] == 0.0
    est = [{"centre": [0.3, 0.503, 0.035], "size": [0.12, 0.05, 0.07], "yaw": 0.0}]
    good = env.map_logits(est)
    _, reward, _, _, info = env.step({"action": 1, "prediction": good})
    expected = math.log1p(math.exp(-4.0)) / math.log(2.0)
    assert info["prediction"]["loss"] == pytest.approx(expected, rel=1e-6)
    assert reward == pytest.approx(-expected, rel=1e-6)
    # a wrong map costs more than the blind guess
    assert env.loss_fn(-good, target) > 1.0


def test_loss_torch_matches_numpy() -> None:
    torch = pytest.importorskip("torch")
    loss = OccupancyMapLoss()
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2, 4, 5)) * 3
    t = (rng.random((2, 4, 5)) > 0.7).astype(np.int8)
    n = loss.numpy(x, t, (2,))
    assert n.shape == (2,)
    np.testing.assert_allclose(loss.torch(torch.as_tensor(x), torch.as_tensor(t), (2,)).numpy(),
                               n, rtol=1e-12)
    p = 1 / (1 + np.exp(-x[0]))
    assert n[0] == pytest.approx(np.mean(-(t[0] * np.log(p) + (1 - t[0]) * np.log(1 - p))))


def test_realistic_profile_reaches_the_env_sensors() -> None:
    from tactgp.robot.profile import load_profile

    traces = {}
    for name in ("ideal", "realistic"):
        env = TactileExplorationEnv(budget=2, probe_mode="dynamic", force_trace=True,
                                    profile=name)
        assert env.sensor_config == load_profile(name).sensor_config(0.02)
        env.reset(seed=0, options={"scene": GLASS})
        obs, *_ = probe(env, "X+", (0.5, 0.03))
        assert obs["contact"] == 1 and abs(obs["depth"][0] - 0.24) < 2e-3
        traces[name] = obs["force_trace"][:, 1:]
    # the same probe read through another sensor: the readings differ
    n = min(len(traces["ideal"]), len(traces["realistic"]))
    assert not np.allclose(traces["ideal"][:n], traces["realistic"][:n], atol=1e-3)


def test_bad_settings_and_inputs_name_the_value(tmp_path) -> None:
    with pytest.raises(ConfigError, match="'fast'"):
        TactileExplorationEnv(probe_mode="fast")
    with pytest.raises(ConfigError, match="dynamic"):
        TactileExplorationEnv(force_trace=True)
    with pytest.raises(ConfigError, match=r"robot\.profile must be one of .*got 'lab'"):
        TactileExplorationEnv(profile="lab")
    with pytest.raises(ConfigError, match=r"budget must be an integer >= 1, got 0"):
        TactileExplorationEnv(budget=0)
    with pytest.raises(ConfigError, match=r"0\.03 m does not divide"):
        TactileExplorationEnv(map_resolution=0.03)
    with pytest.raises(SceneError, match=r"missing\.yaml"):
        TactileExplorationEnv(str(tmp_path / "missing.yaml"))
    env = TactileExplorationEnv(budget=3)
    with pytest.raises(ConfigError, match="'layout'"):
        env.reset(options={"layout": 1})
    env.reset(seed=0)
    with pytest.raises(InvalidInputError, match="dict"):
        env.step(5)
    with pytest.raises(InvalidInputError, match=r"shape \(3, 3\)"):
        env.step({"action": 0, "prediction": np.zeros((3, 3))})
    bad = blind(env)
    bad[2, 7] = np.nan
    with pytest.raises(InvalidInputError, match=r"\[2, 7\]"):
        env.step({"action": 0, "prediction": bad})
    with pytest.raises(InvalidInputError, match=r"got 2\.5"):
        env.step({"action": 2.5, "prediction": blind(env)})
    assert env.probes == []  # no bad step used a probe


def test_scene_file_in_constructor(tmp_path) -> None:
    path = tmp_path / "glass.yaml"
    GLASS.to_yaml(path)
    env = TactileExplorationEnv(str(path), budget=2)
    _, info = env.reset(seed=5)
    assert env.scene == GLASS and info == {"scene_seed": None}


def test_split_budget() -> None:
    grid = {"X+": 6, "Y-": 4, "X-": 6, "Y+": 4}
    assert split_budget(220, grid) == {"X+": 60, "Y-": 40, "X-": 60, "Y+": 40}
    assert split_budget(36, grid) == {"X+": 5, "Y-": 3, "X-": 5, "Y+": 3}
    assert split_budget(20, grid) == {"X+": 0, "Y-": 0, "X-": 0, "Y+": 0}
    with pytest.raises(ConfigError, match="19"):
        split_budget(19, grid)


@pytest.mark.parametrize("acquisition", ["max_variance", "ivr", "boundary_entropy",
                                         "expected_error"])
def test_policy_through_the_env_probes_where_explore_does(acquisition) -> None:
    cfg = compose_config([f"acquisition/probe={acquisition}"])
    env = TactileExplorationEnv(budget=36)
    obs, _ = env.reset(seed=3)
    policy = ExplorationPolicy(env, cfg.model.regression, cfg.acquisition.probe)
    truncated = False
    while not truncated:
        obs, _, _, truncated, _ = env.step({"action": policy.act(obs),
                                            "prediction": blind(env)})
    robot = TactileRobot(generate_scene(load_catalogue(), 5, 3))
    ref = explore(lambda d, c: robot.probe(d, c, mode="geometric"), robot.workspace,
                  cfg.model.regression, cfg.acquisition.probe,
                  budgets={"X+": 5, "Y-": 3, "X-": 5, "Y+": 3})
    got = env.exploration_result()
    assert [r.direction for r in got.directions] == ["X+", "Y-", "X-", "Y+"]
    for g, r in zip(got.directions, ref.directions):
        assert g.order == r.order
    np.testing.assert_array_equal(got.tactile_point_cloud, ref.tactile_point_cloud)
    report = env.localisation_report()
    expected = localise_exploration(ref, bandwidth=None, scene=env.scene,
                                    catalogue=env.catalogue, workspace=env.workspace)
    assert report["n_true"] == 5 and report["n_probes"] == 36
    assert report["objects"] == expected["objects"] and report["nmi"] == expected["nmi"]


def test_importing_the_package_leaves_mujoco_unloaded() -> None:
    code = ("import sys, tactgp.envs, gymnasium; "
            "assert 'tactgp/TactileExploration-v0' in gymnasium.registry; "
            "print('mujoco' in sys.modules, 'tactgp.robot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]
    assert tactgp.envs.TactileExplorationEnv is TactileExplorationEnv  # the lazy name


def test_import_without_gymnasium_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "tactgp.envs")
    with pytest.raises(ImportError, match=r"pip install 'tactgp\[envs\]'") as info:
        importlib.import_module("tactgp.envs")
    assert "gymnasium" in str(info.value)
    assert tactgp.envs.ENV_IDS  # the real module is restored afterwards
