"""Tests of scene files, scene validation and the random scene generator (SI units)."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from tactgp.errors import SceneError
from tactgp.robot import objects as O
from tactgp.robot.scene import (
    PlacedObject,
    Scene,
    add_scene,
    footprint,
    generate_scene,
    polygon_distance,
    validate,
)
from tactgp.robot.workspace import Workspace

CATALOGUE = O.load_catalogue()
WS = Workspace()
SCENES = Path(O.default_catalogue_path()).parent / "scenes"


def _scene(*objs: tuple[str, float, float, float]) -> Scene:
    return Scene([PlacedObject(n, (x, y), yaw) for n, x, y, yaw in objs])


# --- geometry ----------------------------------------------------------------------------


def _sampled_distance(a: np.ndarray, b: np.ndarray, n: int = 150) -> float:
    """Distance between polygon outlines by dense sampling (for disjoint polygons)."""

    def outline(p: np.ndarray) -> np.ndarray:
        t = np.linspace(0, 1, n, endpoint=False)[:, None]
        return np.concatenate([p[k] + t * (p[(k + 1) % len(p)] - p[k]) for k in range(len(p))])

    pa, pb = outline(a), outline(b)
    return float(np.min(np.linalg.norm(pa[:, None] - pb[None], axis=-1)))


def test_polygon_distance_exact_cases() -> None:
    s = CATALOGUE["glass_block"]  # 120 x 50 mm
    a = footprint(s, (0.0, 0.0), 0.0)
    np.testing.assert_allclose(a.max(axis=0), [0.06, 0.025])
    # Side by side along x, 30 mm apart.
    assert polygon_distance(a, footprint(s, (0.15, 0.0), 0.0)) == pytest.approx(0.03)
    # Corner to corner along the diagonal.
    b = footprint(s, (0.12 + 0.03, 0.05 + 0.04), 0.0)
    assert polygon_distance(a, b) == pytest.approx(0.05)
    # Overlapping, and exactly touching, give 0.
    assert polygon_distance(a, footprint(s, (0.05, 0.01), 0.3)) == 0.0
    assert polygon_distance(a, footprint(s, (0.12, 0.0), 0.0)) == pytest.approx(0.0, abs=1e-12)


def test_polygon_distance_matches_sampling_for_rotated_rectangles() -> None:
    rng = np.random.default_rng(3)
    names = list(CATALOGUE)
    checked = 0
    while checked < 20:
        a = footprint(CATALOGUE[rng.choice(names)], rng.uniform(-0.1, 0.1, 2), rng.uniform(-3, 3))
        b = footprint(CATALOGUE[rng.choice(names)], rng.uniform(-0.3, 0.3, 2), rng.uniform(-3, 3))
        d = polygon_distance(a, b)
        if d == 0.0:
            continue
        # Sampling both outlines (vertices included) can only overestimate, by less than
        # the sample spacing (<= 1.8 mm here).
        sampled = _sampled_distance(a, b)
        assert d <= sampled + 1e-12
        assert sampled - d < 1e-3
        checked += 1


# --- files -------------------------------------------------------------------------------


def test_yaml_round_trip(tmp_path: Path) -> None:
    scene = generate_scene(CATALOGUE, 5, seed=11)
    p = tmp_path / "s.yaml"
    scene.to_yaml(p)
    back = Scene.from_yaml(p)
    assert back == scene
    assert back.name == "seed11"


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.yaml")), ids=lambda p: p.name)
def test_example_scenes_are_valid(path: Path) -> None:
    scene = Scene.from_yaml(path)
    touching = "touching" in path.name
    validate(scene, CATALOGUE, WS, min_gap=0.0 if touching else 0.02)
    assert len(scene.objects) == 5
    if touching:
        prints = [footprint(CATALOGUE[o.name], o.position, o.yaw) for o in scene.objects]
        gaps = [polygon_distance(prints[i], prints[j]) for i in range(5) for j in range(i)]
        assert min(gaps) < 1e-3


def test_example_scenes_exist() -> None:
    assert len(list(SCENES.glob("*.yaml"))) >= 2


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("objects: [unclosed", "not valid YAML"),
        ("- just a list", "mapping with an 'objects' list"),
        ("objects: {a: 1}", "'objects' must be a list"),
        ("objects: [{position: [0.1, 0.1]}]", r"object 0: 'name'"),
        ("objects: [{name: foam_block, position: 'here'}]", r"object 0 \('foam_block'\).*position"),
        ("objects: [{name: foam_block, position: [0.1]}]", r"object 0 \('foam_block'\).*position"),
        ("objects: [{name: foam_block, position: [0.3, 0.3], yaw: fast}]", r"'foam_block'.*yaw"),
        ("objects: [{name: foam_block, position: [0.3, 0.3], size: 2}]", "unknown key"),
        ("colour: red\nobjects: []", "unknown top-level"),
    ],
)
def test_malformed_scene_files(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(SceneError, match=match) as err:
        Scene.from_yaml(p)
    assert "bad.yaml" in str(err.value)


def test_missing_scene_file(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="cannot read scene file"):
        Scene.from_yaml(tmp_path / "missing.yaml")


# --- validation --------------------------------------------------------------------------

_GOOD = ("glass_block", 0.2, 0.2, 0.0)


@pytest.mark.parametrize(
    ("second", "match"),
    [
        (("teapot", 0.4, 0.6, 0.0), r"object 1 \('teapot'\): unknown catalogue name"),
        (("glass_block", 0.4, 0.6, 0.0), r"object 1 \('glass_block'\): already placed as object 0"),
        (
            ("metal_bar", 0.60, 0.5, 0.0),
            r"object 1 \('metal_bar'\): footprint leaves the workspace",
        ),
        (("metal_bar", 0.3, 0.98, math.pi / 2), r"object 1 \('metal_bar'\): footprint leaves"),
        (("metal_bar", 0.25, 0.22, 0.4), r"object 1 \('metal_bar'\): overlaps object 0"),
        # 120 mm glass block ends at x = 0.26; the bar starts 10 mm later: too close.
        (("metal_bar", 0.26 + 0.01 + 0.115, 0.2, 0.0), r"object 1 \('metal_bar'\): only 10.0 mm"),
        (("metal_bar", 0.3, math.nan, 0.0), r"object 1 \('metal_bar'\): position"),
    ],
)
def test_validate_names_the_bad_object(second: tuple, match: str) -> None:
    with pytest.raises(SceneError, match=match):
        validate(_scene(_GOOD, second), CATALOGUE, WS)


def test_validate_gap_rule_and_touching() -> None:
    # Exactly touching: allowed with min_gap = 0 only.
    touching = _scene(_GOOD, ("metal_bar", 0.26 + 0.115, 0.2, 0.0))
    validate(touching, CATALOGUE, WS, min_gap=0.0)
    with pytest.raises(SceneError, match=r"only 0\.0 mm"):
        validate(touching, CATALOGUE, WS)
    # A rotated rectangle whose bounding circles would overlap but whose footprints are
    # 25 mm apart passes a 20 mm gap.
    apart = _scene(_GOOD, ("metal_bar", 0.2, 0.2 + 0.025 + 0.025 + 0.02, 0.0))
    validate(apart, CATALOGUE, WS)
    with pytest.raises(SceneError, match="min_gap"):
        validate(apart, CATALOGUE, WS, min_gap=-1.0)


# --- generator ---------------------------------------------------------------------------


def test_generator_is_reproducible() -> None:
    a = generate_scene(CATALOGUE, 5, seed=7)
    assert a == generate_scene(CATALOGUE, 5, seed=7)
    assert a != generate_scene(CATALOGUE, 5, seed=8)
    assert len({o.name for o in a.objects}) == 5


def test_generator_never_overlaps_over_many_seeds() -> None:
    for seed in range(150):
        scene = generate_scene(CATALOGUE, 5, seed=seed)
        validate(scene, CATALOGUE, WS, min_gap=0.02)
        for o in scene.objects:
            assert WS.contains_xy(footprint(CATALOGUE[o.name], o.position, o.yaw), 0.02).all()


def test_generator_touching_variant() -> None:
    touching_pairs = 0
    for seed in range(40):
        scene = generate_scene(CATALOGUE, 5, seed=seed, allow_touching=True)
        validate(scene, CATALOGUE, WS, min_gap=0.0)
        prints = [footprint(CATALOGUE[o.name], o.position, o.yaw) for o in scene.objects]
        touching_pairs += sum(
            polygon_distance(prints[i], prints[j]) < 1e-3 for i in range(5) for j in range(i)
        )
    assert touching_pairs >= 20


def test_generator_names_and_errors() -> None:
    names = ["foam_block", "metal_bar"]
    scene = generate_scene(CATALOGUE, 2, seed=0, names=names)
    assert [o.name for o in scene.objects] == names
    with pytest.raises(SceneError, match="could not place 20 objects"):
        generate_scene(CATALOGUE, 20, seed=0, min_gap=0.1, max_tries=300)
    with pytest.raises(SceneError, match="unknown catalogue name"):
        generate_scene(CATALOGUE, 1, seed=0, names=["teapot"])
    with pytest.raises(SceneError, match="distinct"):
        generate_scene(CATALOGUE, 2, seed=0, names=["foam_block", "foam_block"])
    with pytest.raises(SceneError, match="k = 21"):
        generate_scene(CATALOGUE, 21, seed=0)


def test_add_scene_builds_every_object() -> None:
    scene = generate_scene(CATALOGUE, 5, seed=2)
    spec = mujoco.MjSpec()
    bodies = add_scene(spec.worldbody, scene, CATALOGUE)
    assert len(bodies) == 5
    model = spec.compile()
    assert O.object_names(model) == [o.label for o in scene.objects]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for o in scene.objects:
        bid = model.body(O.object_body_name(o.name)).id
        np.testing.assert_allclose(data.xpos[bid][:2], o.position, atol=1e-12)
