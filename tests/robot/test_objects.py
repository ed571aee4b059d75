"""Tests of the object catalogue and of how objects are built in MuJoCo (SI units)."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from tactgp.errors import ConfigError, SceneError
from tactgp.robot import objects as O
from tactgp.robot.sim import Sim

CATALOGUE = O.load_catalogue()

# What "confusable" and "easy" mean per property; catalogue.md states the same thresholds.
STIFFNESS_CLOSE = 0.10  # relative difference of K
STIFFNESS_FAR = 4.0  # ratio of K
ETA_CLOSE = 0.03
ETA_FAR = 0.3


def _stiffness_relation(a: O.ObjectSpec, b: O.ObjectSpec) -> str:
    lo, hi = sorted((a.stiffness, b.stiffness))
    if (hi - lo) / hi <= STIFFNESS_CLOSE:
        return "close"
    return "far" if hi / lo >= STIFFNESS_FAR else "mid"


def _com_relation(a: O.ObjectSpec, b: O.ObjectSpec) -> str:
    diff = abs(a.eta - b.eta)
    if diff <= ETA_CLOSE:
        return "close"
    return "far" if diff >= ETA_FAR else "mid"


def _texture_relation(a: O.ObjectSpec, b: O.ObjectSpec) -> str:
    if a.smooth and b.smooth:
        return "close"  # told apart by friction only (catalogue.md)
    if a.smooth != b.smooth:
        coarse = max(a.ridge_pitch, b.ridge_pitch)
        return "far" if coarse >= 0.005 else "mid"
    same_shape = a.ridge_height == b.ridge_height and a.ridge_width == b.ridge_width
    rel = abs(a.ridge_pitch - b.ridge_pitch) / max(a.ridge_pitch, b.ridge_pitch)
    if same_shape and rel <= 0.15:
        return "close"
    return "far" if rel >= 0.5 else "mid"


RELATIONS = {
    "stiffness": _stiffness_relation,
    "texture": _texture_relation,
    "com": _com_relation,
}


def _pairs() -> list[tuple[O.ObjectSpec, O.ObjectSpec]]:
    return list(itertools.combinations(CATALOGUE.values(), 2))


# --- catalogue ---------------------------------------------------------------------------


def test_catalogue_has_20_valid_objects_sized_for_workspace_and_gripper() -> None:
    assert len(CATALOGUE) == 20
    for name, s in CATALOGUE.items():
        assert s.name == name
        s.check()
        assert 0.10 <= s.length <= 0.26, name
        assert 0.03 <= s.width <= 0.09, name
        assert 0.04 <= s.height <= 0.10, name
        assert s.length >= s.width, name
        # B and C sit 25 mm either side of A; the lift search needs room for them.
        assert abs(s.com_offset) <= s.length / 2 - 0.035, name
        assert s.smooth or s.ridge_pitch <= (s.height - 2 * O.PAD_INSET) / 4
    assert {s.material for s in CATALOGUE.values()} >= {"wood", "glass", "metal", "plastic"}


@pytest.mark.parametrize("prop", sorted(RELATIONS))
def test_each_property_has_confusable_and_easy_pairs(prop: str) -> None:
    rel = [RELATIONS[prop](a, b) for a, b in _pairs()]
    assert rel.count("close") >= 3, f"{prop}: too few confusable pairs"
    assert rel.count("far") >= 10, f"{prop}: too few easy pairs"


def test_every_pair_is_told_apart_by_some_property_and_no_property_alone_suffices() -> None:
    for a, b in _pairs():
        rels = {p: f(a, b) for p, f in RELATIONS.items()}
        assert any(r != "close" for r in rels.values()), (a.name, b.name, rels)
    # Independence: the confusable pairs of one property differ in another property.
    for prop, f in RELATIONS.items():
        close = [(a, b) for a, b in _pairs() if f(a, b) == "close"]
        assert all(
            any(g(a, b) != "close" for q, g in RELATIONS.items() if q != prop) for a, b in close
        )


def test_smooth_textures_differ_only_in_friction() -> None:
    smooth = [s for s in CATALOGUE.values() if s.smooth]
    assert len(smooth) >= 3
    assert len({s.friction for s in smooth}) == len(smooth)


def _write(tmp_path: Path, objects: dict) -> Path:
    p = tmp_path / "cat.yaml"
    p.write_text(yaml.safe_dump({"objects": objects}))
    return p


def _entry(**over: object) -> dict:
    base = {
        f.name: getattr(CATALOGUE["wood_block"], f.name)
        for f in dataclasses.fields(O.ObjectSpec)
        if f.name != "name"
    }
    base.update(over)
    return base


@pytest.mark.parametrize(
    ("over", "words"),
    [
        ({"mass": -1.0}, ["'bad'", "mass"]),
        ({"stiffness": "stiff"}, ["'bad'", "stiffness"]),
        ({"material": "cheese"}, ["'bad'", "material", "wood"]),
        ({"length": 0.02}, ["'bad'", "length"]),
        ({"com_offset": 0.2}, ["'bad'", "com_offset"]),
        ({"ridge_height": 0.001}, ["'bad'", "ridge_height"]),
        ({"ridge_pitch": 0.002, "ridge_height": 0.0003, "ridge_width": 0.003}, ["ridge_width"]),
        ({"colour": "red"}, ["'bad'", "colour"]),
    ],
)
def test_bad_catalogue_field_names_object_and_field(
    tmp_path: Path, over: dict, words: list[str]
) -> None:
    with pytest.raises(ConfigError) as err:
        O.load_catalogue(_write(tmp_path, {"bad": _entry(**over)}))
    for w in words:
        assert w in str(err.value)


def test_missing_field_missing_file_and_bad_yaml(tmp_path: Path) -> None:
    entry = _entry()
    del entry["friction"]
    with pytest.raises(ConfigError, match=r"'bad'.*friction"):
        O.load_catalogue(_write(tmp_path, {"bad": entry}))
    with pytest.raises(ConfigError, match="cannot read"):
        O.load_catalogue(tmp_path / "nope.yaml")
    p = tmp_path / "broken.yaml"
    p.write_text("objects: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        O.load_catalogue(p)


# --- building ----------------------------------------------------------------------------


def _world(
    specs: list[tuple[O.ObjectSpec, tuple[float, float], float]],
) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.0005
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.0, 1.0, 0.01], pos=[0, 0, -0.01]
    )
    for s, xy, yaw in specs:
        O.add_object(spec.worldbody, s, xy, yaw, s.name)
    return spec


def test_add_object_compiles_with_named_parts_and_geom_labels() -> None:
    a, b = CATALOGUE["metal_box_knurled"], CATALOGUE["glass_block"]
    model = _world([(a, (0.0, 0.0), 0.3), (b, (0.3, 0.0), 0.0)]).compile()
    assert O.object_names(model) == [a.name, b.name]
    ids = O.object_geom_ids(model, a.name)
    assert len(ids) == 3 + 2 * a.n_ridges
    assert len(O.object_geom_ids(model, b.name)) == 3
    labels = O.geom_object_names(model)
    assert labels[model.geom("table").id] is None
    assert {labels[g] for g in ids} == {a.name}
    for part in ("core", "pad+y", "pad-y", "pad-y/ridge0"):
        assert model.geom(O.object_element_name(a.name, part)).id in ids
    for side in (1, -1):
        j = model.joint(O.pad_joint_name(a.name, side))
        assert j.stiffness[0] == a.stiffness
        np.testing.assert_allclose(j.range, O.PAD_RANGE)
    with pytest.raises(SceneError, match="no object"):
        O.object_geom_ids(model, "ghost")


def test_outer_width_is_the_catalogue_width() -> None:
    s = CATALOGUE["rubber_block"]
    model = _world([(s, (0.0, 0.0), 0.0)]).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ymax = max(
        data.geom_xpos[g, 1] + model.geom_size[g, 1] for g in O.object_geom_ids(model, s.name)
    )
    assert ymax == pytest.approx(s.width / 2, abs=1e-12)


@pytest.mark.parametrize("name", ["sponge_bar", "metal_bar", "wood_bar_weighted", "glass_block"])
def test_com_offset_and_mass_in_compiled_model(name: str) -> None:
    s = CATALOGUE[name]
    yaw = 0.7
    model = _world([(s, (0.2, 0.1), yaw)]).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    bid = model.body(O.object_body_name(name)).id
    assert model.body_subtreemass[bid] == pytest.approx(s.mass, abs=1e-12)
    expected = np.array([0.2, 0.1, s.height / 2]) + s.com_offset * np.array(
        [np.cos(yaw), np.sin(yaw), 0.0]
    )
    np.testing.assert_allclose(data.subtree_com[bid], expected, atol=1e-9)


def test_object_rests_on_table_without_drift() -> None:
    specs = [
        (CATALOGUE["foam_block"], (0.0, 0.0), 0.0),
        (CATALOGUE["metal_bar"], (0.3, 0.0), 1.0),
        (CATALOGUE["wood_block_ribbed"], (0.0, 0.3), -0.5),
    ]
    sim = Sim(_world(specs).compile())
    sim.step(400)  # 0.2 s to settle
    start = sim.data.qpos.copy()
    sim.step(3600)  # 1.8 s more
    assert np.all(np.isfinite(sim.data.qpos))
    for s, xy, _ in specs:
        bid = sim.model.body(O.object_body_name(s.name)).id
        adr = sim.model.jnt_qposadr[sim.model.body_jntadr[bid]]
        assert np.linalg.norm(sim.data.qpos[adr : adr + 3] - start[adr : adr + 3]) < 1e-5
        np.testing.assert_allclose(sim.data.qpos[adr : adr + 2], xy, atol=1e-4)
        assert sim.data.qpos[adr + 2] == pytest.approx(s.height / 2, abs=5e-4)
    assert np.abs(sim.data.qvel).max() < 1e-3


# --- pressing ----------------------------------------------------------------------------

_TIP_RADIUS = 0.01
_KP = 2.0e5
_TIP_MASS = 0.05


def _press_world(spec: O.ObjectSpec) -> mujoco.MjModel:
    """The object between two position-servoed spheres that close along y on its faces
    (two, so that the object is pinched rather than pushed away)."""
    ms = _world([(spec, (0.0, 0.0), 0.0)])
    for side in (1, -1):
        body = ms.worldbody.add_body(
            name=f"finger{side}", pos=[0.0, side * (spec.width / 2 + 0.012), spec.height / 2]
        )
        body.add_joint(name=f"slide{side}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, -side, 0])
        body.add_geom(
            name=f"tip{side}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[_TIP_RADIUS, 0, 0],
            mass=_TIP_MASS,
        )
        act = ms.add_actuator(
            name=f"servo{side}", target=f"slide{side}", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.set_to_position(kp=_KP, kv=2 * np.sqrt(_KP * _TIP_MASS))
    return ms.compile()


def _tip_forces(sim: Sim) -> np.ndarray:
    m, d = sim.model, sim.data
    tips = [m.geom("tip1").id, m.geom("tip-1").id]
    f = np.zeros(2)
    buf = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        for k, g in enumerate(tips):
            if g in (c.geom1, c.geom2):
                mujoco.mj_contactForce(m, d, i, buf)
                f[k] += np.linalg.norm(buf[:3])
    return f


def _press(spec: O.ObjectSpec, extra: float = 0.001) -> float:
    """Close both fingers to light contact (0.5 N), then ``extra`` more; mean force change."""
    sim = Sim(_press_world(spec))
    sim.step(400)
    q = 0.0
    while not np.all(_tip_forces(sim) > 0.5):
        q += 0.01 * sim.timestep  # 10 mm/s
        assert q < 0.02, "no contact"
        sim.data.ctrl[:] = q
        sim.step()
    sim.step(1000)
    before = _tip_forces(sim)
    n = 400
    for i in range(n):
        sim.data.ctrl[:] = q + extra * min(1.0, 2 * i / n)
        sim.step()
    sim.step(1000)
    return float(np.mean(_tip_forces(sim) - before))


def test_press_force_increases_with_stiffness_and_ignores_mass() -> None:
    # One object from each stiffness group, softest to stiffest.
    names = ["foam_block", "rubber_block", "plastic_box", "wood_block", "glass_block"]
    light = [_press(dataclasses.replace(CATALOGUE[n], mass=0.1)) for n in names]
    heavy = [_press(dataclasses.replace(CATALOGUE[n], mass=0.45)) for n in names]
    assert np.all(np.diff(light) > 0.3)
    np.testing.assert_allclose(heavy, light, rtol=0.03)
    # The spring dominates the series compliance: about K x 1 mm, less the contact's
    # and servo's share at the stiff end (catalogue.md, "Measured").
    k = np.array([CATALOGUE[n].stiffness for n in names])
    ratio = np.array(light) / (k * 0.001)
    assert np.all((ratio > 0.55) & (ratio < 1.05)), ratio


def test_add_object_rejects_bad_arguments() -> None:
    ms = mujoco.MjSpec()
    s = CATALOGUE["foam_block"]
    with pytest.raises(SceneError, match="position"):
        O.add_object(ms.worldbody, s, (0.0, np.nan), 0.0, "a")
    with pytest.raises(SceneError, match="yaw"):
        O.add_object(ms.worldbody, s, (0.0, 0.0), np.inf, "a")
    with pytest.raises(SceneError, match="name"):
        O.add_object(ms.worldbody, s, (0.0, 0.0), 0.0, "a/b")


def test_pad_mass_keeps_total_mass_and_com_and_restores_the_model() -> None:
    specs = [(CATALOGUE["foam_block"], (0.0, 0.0), 0.0), (CATALOGUE["metal_bar"], (0.3, 0.0), 1.0)]
    sim = Sim(_world(specs).compile())
    m = sim.model
    saved = {f: getattr(m, f).copy() for f in ("body_mass", "body_ipos", "body_inertia",
                                               "dof_damping", "body_subtreemass",
                                               "dof_invweight0", "body_invweight0")}

    def com(name: str) -> tuple[float, np.ndarray]:
        sim.forward()
        root = m.body(O.object_body_name(name)).id
        ids = [b for b in range(m.nbody) if m.body_rootid[b] == root]
        mass = m.body_mass[ids]
        return float(mass.sum()), (sim.data.xipos[ids] * mass[:, None]).sum(0) / mass.sum()

    before = {s.name: com(s.name) for s, _, _ in specs}
    with O.pad_mass(m, 0.025):
        for s, _, _ in specs:
            root = m.body(O.object_body_name(s.name)).id
            pads = [b for b in range(m.nbody) if m.body_parentid[b] == root]
            np.testing.assert_allclose(m.body_mass[pads], 0.025)
            mass, c = com(s.name)
            assert mass == pytest.approx(s.mass, rel=1e-12)
            np.testing.assert_allclose(c, before[s.name][1], atol=1e-12)
        assert m.body_subtreemass[m.body(O.object_body_name("foam_block")).id] == pytest.approx(
            CATALOGUE["foam_block"].mass
        )
    for f, v in saved.items():
        np.testing.assert_array_equal(getattr(m, f), v)
    with pytest.raises(SceneError, match="too light"), O.pad_mass(m, 0.05):
        pass
    for f, v in saved.items():
        np.testing.assert_array_equal(getattr(m, f), v)

