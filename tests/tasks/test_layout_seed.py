"""The re-arranged layout's seed: derived from the run seed unless set."""
import pytest

from tactgp.config import compose_config
from tactgp.errors import ConfigError
from tactgp.robot.objects import load_catalogue
from tactgp.tasks.chain import LAYOUT_SEED_OFFSET, _rearranged, layout_seed
from tactgp.tasks.from_config import load_scene, make_workspace


def test_null_layout_seed_follows_the_run_seed() -> None:
    assert compose_config(overrides=["seed=7"]).recognise.layout_seed is None
    assert layout_seed(compose_config(overrides=["seed=7"])) == LAYOUT_SEED_OFFSET + 7
    assert layout_seed(compose_config(overrides=["seed=0"])) == LAYOUT_SEED_OFFSET
    assert layout_seed(compose_config(overrides=["seed=7", "recognise.layout_seed=42"])) == 42


@pytest.mark.parametrize("bad", ["-1", "1.5", "true", "abc"])
def test_bad_layout_seed_is_named(bad) -> None:
    with pytest.raises(ConfigError, match=r"recognise.layout_seed must be a non-negative"):
        layout_seed(compose_config(overrides=[f"recognise.layout_seed={bad}"]))


def test_run_seeds_re_arrange_differently() -> None:
    """Two run seeds with the same objects get different second-layout poses; a fixed
    layout seed gives the same ones."""
    catalogue = load_catalogue()
    poses = {}
    for seed, fixed in ((3, None), (4, None), (3, 55), (4, 55)):
        o = [f"seed={seed}"] + ([f"recognise.layout_seed={fixed}"] if fixed else [])
        cfg = compose_config(overrides=o)
        ws = make_workspace(cfg)
        scene1 = load_scene(compose_config(overrides=["seed=3"]), catalogue, ws)
        scene2, _ = _rearranged(cfg, scene1, catalogue, ws, keep=None)
        poses[seed, fixed] = [(p.name, tuple(round(float(v), 6) for v in p.position))
                              for p in scene2.objects]
    assert poses[3, None] != poses[4, None]
    assert poses[3, 55] == poses[4, 55]
    assert sorted(n for n, _ in poses[3, None]) == sorted(n for n, _ in poses[4, None])
