"""tactgp.experiments.e2: seeding, variation, the search truncation, and a tiny end-to-end
run (record -> resumable rerun -> features table -> report) on the real robot."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from tactgp.config import compose_config
from tactgp.errors import ConfigError
from tactgp.experiments import e2, e2_record, e2_report
from tactgp.perception.stiffness import stiffness_feature
from tactgp.perception.texture import slide_texture
from tactgp.robot.objects import load_catalogue
from tactgp.robot.scene import PlacedObject, Scene, validate
from tactgp.robot.signals import ObjectEstimate
from tactgp.robot.workspace import Workspace
from tactgp.tasks.from_config import sensor_config


def _overrides(tmp_path: Path, objects: str, actions: str, reps: int = 2) -> list[str]:
    # the small Gaussian errors: every repetition succeeds, so the folds and figures of
    # these two-repetition runs exist (a measured error can leave nothing to grasp:
    # test_a_measured_error_runs_as_the_chain_acts)
    return [f"e2.out_dir={tmp_path / 'runs'}", f"e2.results_dir={tmp_path / 'results'}",
            f"e2.objects={objects}", f"e2.actions={actions}", f"e2.repetitions={reps}",
            "e2.workers=1", "e2.report.folds=2", "e2.localisation_error.source=gaussian",
            "e2.placement.mode=spot"]


def test_repetition_seeds_are_deterministic_and_distinct() -> None:
    a = e2_record.repetition_seeds(0, 3, "press", 5)
    b = e2_record.repetition_seeds(0, 3, "press", 5)
    assert a[1] == b[1] and a[0].random() == b[0].random()
    seeds = {e2_record.repetition_seeds(0, o, act, r)[1]
             for o in range(20) for act in e2_record.ACTIONS for r in range(20)}
    assert len(seeds) == 20 * 3 * 20


def test_variation_stays_within_the_configured_bounds() -> None:
    cfg = compose_config(["+experiment=e2", "e2.localisation_error.source=gaussian",
                          "e2.placement.mode=spot"]).e2
    rng = np.random.default_rng(0)
    draws = [e2_record.draw_variation(cfg, rng) for _ in range(500)]
    along = np.array([d["along_error"] for d in draws])
    across = np.array([d["across_error"] for d in draws])
    yaw_err = np.array([d["yaw_error"] for d in draws])
    pos = np.array([d["position"] for d in draws])
    le, pl = cfg.localisation_error, cfg.placement
    assert np.abs(along).max() <= le.along_max and np.abs(across).max() <= le.across_max
    assert np.abs(yaw_err).max() <= le.yaw_max
    assert abs(along.std() - le.along_std) < 0.25 * le.along_std
    assert np.abs(pos - np.asarray(pl.centre)).max() <= pl.position_range
    # the estimate's centre is off by the object-frame error rotated by the true yaw
    for d in draws[:5]:
        true = ObjectEstimate(centre=np.array([*d["position"], 0.03]),
                              size=np.array([0.2, 0.05, 0.06]), yaw=d["yaw"])
        est = e2_record.estimate_of(true, d)
        axis = np.array([np.cos(d["yaw"]), np.sin(d["yaw"])])
        assert abs((est.centre[:2] - true.centre[:2]) @ axis - d["along_error"]) < 1e-12


def test_a_measured_error_runs_as_the_chain_acts() -> None:
    """E2's default source on glass_block's first two press repetitions (seed 0): the
    first draws a sliver box 20 mm off across (width ratio 0.17), the descent meets the
    object and the side touch cannot place the face, so the repetition fails and says
    why; the second draws a box within 1 mm, and its S is the true pose's."""
    cfg = compose_config(["+experiment=e2", "e2.placement.mode=spot"])
    spec = load_catalogue()["glass_block"]
    out = []
    for rep in range(2):
        rng, noise = e2_record.repetition_seeds(0, 16, "press", rep)
        v = e2_record.draw_variation(cfg.e2, rng)
        out.append((v, e2_record.record_repetition(spec, "press", v, noise, cfg.e2,
                                                  sensor_config(cfg))))
    (v0, r0), (v1, r1) = out
    assert v0["width_ratio"] < 0.2 and abs(v0["across_error"]) > 0.015
    assert "re-localising it by touch failed too" in r0["info"]["error"]
    assert r0["features"] == {} and r0["signals"] == []
    assert abs(v1["along_error"]) < 0.01 and r1["info"]["error"] == ""
    truth = dict(v1, along_error=0.0, across_error=0.0, yaw_error=0.0, source="gaussian")
    ref = e2_record.record_repetition(spec, "press", truth, 1, cfg.e2, sensor_config(cfg))
    assert r1["features"]["stiffness"] == pytest.approx(ref["features"]["stiffness"], rel=0.01)


def test_workspace_placement_is_the_layouts() -> None:
    """E2's default placement: one object placed as generate_scene places a layout's."""
    cfg = compose_config(["+experiment=e2"]).e2
    assert cfg.placement.mode == "workspace"
    ws = Workspace()
    draws = [e2_record.draw_variation(cfg, np.random.default_rng(k), "metal_bar")
             for k in range(200)]
    # a 230 mm bar, among the longest: its footprint must still fit every time
    for d in draws:
        scene = Scene([PlacedObject("metal_bar", tuple(d["position"]), d["yaw"])])
        validate(scene, load_catalogue(), ws)
    pos = np.array([d["position"] for d in draws])
    # spread over the table, not one spot; yaws all round
    assert np.ptp(pos[:, 0]) > 0.3 and np.ptp(pos[:, 1]) > 0.6
    yaws = np.mod([d["yaw"] for d in draws], np.pi)
    assert np.histogram(yaws, bins=4, range=(0, np.pi))[0].min() > 30
    again = e2_record.draw_variation(cfg, np.random.default_rng(7), "metal_bar")
    np.testing.assert_array_equal(again["position"], draws[7]["position"])
    with pytest.raises(ConfigError, match="needs the object's name"):
        e2_record.draw_variation(cfg, np.random.default_rng(0))


def test_truncate_search_applies_gamma_afterwards() -> None:
    positions = [0.0, 0.02, 0.01, 0.015]
    assert e2_record.truncate_search(positions, [0.1, 0.95, 0.3, 0.99], 0.9) == (2, "torque")
    assert e2_record.truncate_search(positions, [0.1, 0.5, 0.3, 0.2], 0.9) == (4, "")


def test_failed_repetition_is_recorded_as_nan(tmp_path: Path) -> None:
    cfg = compose_config(["+experiment=e2"])
    info = {"true_centre": np.zeros(3), "true_yaw": 0.0, "est_centre": np.zeros(3),
            "est_yaw": 0.0, "noise_seed": 1, "error": "RobotError: slipped", "wall_s": 1.0,
            "sim_s": 2.0}
    path = tmp_path / "x__lift.npz"
    e2_record.write_shard(path, "x", 0, "lift",
                          [{"features": {}, "signals": [], "info": info}], cfg)
    shard = e2_record.read_shard(path)
    assert shard["failed"].tolist() == [True] and np.isnan(shard["f_eta"][0])
    assert shard["f_stopped_by"][0] == "failed" and shard["f_positions"].shape == (1, 20)
    assert shard["meta"]["errors"] == ["RobotError: slipped"]


def test_e2_end_to_end_press_and_slide(tmp_path: Path, capsys) -> None:
    """Two objects x press, slide x 2 repetitions: shards, resumable rerun, table, report."""
    ov = _overrides(tmp_path, "[foam_block,glass_block]", "[press,slide]")
    assert e2.main(ov) == 0
    runs, results = tmp_path / "runs" / "jobs", tmp_path / "runs" / "report"
    assert sorted(p.name for p in runs.iterdir()) == [
        "foam_block__press", "foam_block__slide", "glass_block__press", "glass_block__slide"]
    assert not (tmp_path / "results").exists()  # a small run publishes nothing
    capsys.readouterr()
    e2.main([*ov, "e2.stage=record"])
    assert "4 of 4 jobs already done" in capsys.readouterr().out

    shard = e2_record.read_shard(runs / "glass_block__press" / "shard.npz")
    assert shard["meta"]["label"] == 16 and shard["forces"].dtype == np.float32
    # each stored signal gives back its repetition's feature (a failed repetition, e.g.
    # one whose drawn localisation error left nothing to grasp, stores none)
    assert len(shard["seg_rep"]) >= 1
    for seg, rep in enumerate(shard["seg_rep"]):
        s = e2_record.shard_signals(shard, seg)
        assert s.kind == "press"
        np.testing.assert_allclose(stiffness_feature(s), shard["f_stiffness"][rep], rtol=1e-3)
    slide = e2_record.read_shard(runs / "foam_block__slide" / "shard.npz")
    assert len(slide["seg_rep"]) >= 1
    for seg, rep in enumerate(slide["seg_rep"]):
        np.testing.assert_allclose(slide_texture(e2_record.shard_signals(slide, seg), "paper"),
                                   slide["f_texture_paper"][rep], rtol=1e-2, atol=1e-4)

    with np.load(results / "features.npz") as z:
        assert z["texture_extended"].shape == (4, 21) and z["object"].tolist()[0] == "foam_block"
        assert np.all(np.isnan(z["eta"]))
    rows = (results / "features.csv").read_text().splitlines()
    assert len(rows) == 5
    for name in ("report.md", "accuracy.csv", "feature_distributions.png",
                 "confusion_stiffness.png", "confused_pairs_texture_paper.csv", "config.yaml"):
        assert (results / name).is_file(), name
    assert "stiffness S (press)" in (results / "report.md").read_text()
    cfg = OmegaConf.load(results / "config.yaml")
    assert cfg.e2.repetitions == 2


def test_changed_config_is_refused_in_the_same_folder(tmp_path: Path, capsys) -> None:
    """Shards of other settings never mix in one sweep folder: one line, status 2."""
    ov = _overrides(tmp_path, "[plastic_box]", "[press]", reps=1)
    e2.main([*ov, "e2.stage=record"])
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        e2.main([*ov, "e2.stage=record", "e2.localisation_error.along_std=0.001"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds results of other settings" in err
    meta = e2_record.read_shard(tmp_path / "runs" / "jobs" / "plastic_box__press"
                                / "shard.npz")["meta"]
    assert meta["config"]["localisation_error"]["along_std"] == 0.002
    assert json.dumps(meta)


@pytest.mark.slow
def test_e2_end_to_end_lift(tmp_path: Path) -> None:
    """Two objects x one CoM search x 2 repetitions, through the report."""
    ov = _overrides(tmp_path, "[foam_block,sponge_bar]", "[lift]")
    e2.main(ov)
    with np.load(tmp_path / "runs" / "report" / "features.npz") as z:
        ok = ~z["lift_failed"]
        assert ok.sum() >= 3
        err = np.abs(z["com_estimate"] - z["true_com_in_estimate"])[ok]
        assert np.all(err < 0.005)
        assert np.all(z["n_lifts_gamma"][ok] <= z["n_lifts"][ok])


def test_more_repetitions_extend_a_shard(tmp_path: Path, capsys) -> None:
    """Asking for more repetitions keeps the recorded ones and records only the rest;
    a repetition is the same whether recorded first or later (its own seeds)."""
    ov = _overrides(tmp_path, "[plastic_box]", "[press]", reps=1)
    e2.main([*ov, "e2.stage=record"])
    shard = tmp_path / "runs" / "jobs" / "plastic_box__press" / "shard.npz"
    first = e2_record.read_shard(shard)
    capsys.readouterr()
    e2.main([*ov, "e2.stage=record", "e2.repetitions=2"])
    assert "1 new reps (kept 1)" in capsys.readouterr().out
    both = e2_record.read_shard(shard)
    assert both["meta"]["repetitions"] == 2
    n = first["seg_offsets"][1]
    np.testing.assert_array_equal(both["forces"][..., :n], first["forces"])
    assert both["f_stiffness"][0] == first["f_stiffness"][0]
    other = tmp_path / "other"
    e2.main([f"e2.out_dir={other}", f"e2.results_dir={tmp_path / 'r2'}",
             "e2.objects=[plastic_box]", "e2.actions=[press]", "e2.repetitions=2",
             "e2.workers=1", "e2.stage=record",
             "e2.localisation_error.source=gaussian", "e2.placement.mode=spot"])
    again = e2_record.read_shard(other / "jobs" / "plastic_box__press" / "shard.npz")
    np.testing.assert_array_equal(again["f_stiffness"], both["f_stiffness"])


def test_cross_validate_matches_a_hand_written_fold_loop() -> None:
    """cross_validate (cross_val_predict + confusion_matrix) against the explicit loop
    over the same StratifiedKFold folds that E2 ran before."""
    from sklearn.model_selection import StratifiedKFold

    from tactgp.models import OneVsAllGPC

    rng = np.random.default_rng(3)
    y = np.repeat([4, 7, 9], 8)  # labels as in the features table: object indices
    X = 0.8 * (y[:, None] == np.array([4, 7, 9])) + rng.normal(0, 0.5, (len(y), 3))
    grid = [0.35, 0.7]
    out = e2_report.cross_validate({"p": (X, y)}, 4, 11, workers=1, lengthscale_factors=grid)
    accs, conf, classes, proba = out["p"]
    expected_accs, expected_conf = [], np.zeros((3, 3), dtype=int)
    expected_proba = np.zeros((len(y), 3))
    folds = StratifiedKFold(n_splits=4, shuffle=True, random_state=11).split(X, y)
    for train, test in folds:
        clf = OneVsAllGPC(lengthscale_factors=tuple(grid)).fit(X[train], y[train])
        pred = clf.predict(X[test])
        expected_proba[test] = clf.predict_proba(X[test])
        expected_accs.append(np.mean(pred == y[test]))
        for a, b in zip(y[test], pred):
            expected_conf[[4, 7, 9].index(a), [4, 7, 9].index(b)] += 1
    assert classes == [4, 7, 9]
    np.testing.assert_array_equal(accs, expected_accs)
    np.testing.assert_array_equal(conf, expected_conf)
    np.testing.assert_allclose(proba, expected_proba, rtol=0, atol=1e-12)
    assert conf.sum() == len(y) and 0.3 < accs.mean() < 1.0  # errors to count, not chance


def test_calibration_by_hand(tmp_path) -> None:
    """Four predictions over classes (2, 5): confidences 0.95, 0.65, 0.92, 0.55; right,
    right, wrong, right. Bins of 0.1: [0.9, 1) holds 0.95 and 0.92 (mean 0.935, accuracy
    1/2), [0.6, 0.7) 0.65 (right), [0.5, 0.6) 0.55 (right): ECE = (2 * 0.435 + 0.35 +
    0.45) / 4 = 0.4175."""
    proba = np.array([[0.95, 0.05], [0.35, 0.65], [0.08, 0.92], [0.55, 0.45]])
    y = np.array([2, 5, 2, 2])
    cal = e2_report.calibration(proba, [2, 5], y)
    assert cal["ece"] == pytest.approx(0.4175, abs=1e-12)
    assert cal["confident"] == 2 and cal["confident_accuracy"] == pytest.approx(0.5)
    assert cal["mean_confidence"] == pytest.approx(0.7675)
    assert [b["n"] for b in cal["bins"]] == [1, 1, 2]
    from tactgp.experiments import figures
    e2_report._plot_reliability(figures.pyplot(), {"stiffness": cal["bins"]},
                                tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 1000


def test_true_com_is_scored_by_the_objects_own_yaw() -> None:
    """A box placed at yaw 200 degrees looks like one at 20 (TactileRobot.true_estimate
    gives 20), but its centre of mass (+30 mm along its own +x) lies 30 mm along the
    20-degree frame's -x: by hand, centre (0.3, 0.5), frame centred there at 20 degrees."""
    frame = ObjectEstimate(centre=np.array([0.3, 0.5, 0.03]), size=np.array([0.2, 0.05, 0.06]),
                           yaw=np.radians(20.0))
    turned = e2_record.true_com_in_frame(np.array([0.3, 0.5, 0.03]), np.radians(200.0),
                                         0.030, frame)
    assert turned == pytest.approx(-0.030, abs=1e-12)
    same = e2_record.true_com_in_frame(np.array([0.3, 0.5, 0.03]), np.radians(20.0),
                                       0.030, frame)
    assert same == pytest.approx(0.030, abs=1e-12)
    # a frame 5 mm along and 2 degrees off: 0.03 * cos(2 deg) - 0.005
    off = ObjectEstimate(centre=np.array([0.3 + 0.005 * np.cos(np.radians(20.0)),
                                          0.5 + 0.005 * np.sin(np.radians(20.0)), 0.03]),
                         size=frame.size, yaw=np.radians(22.0))
    expected = 0.030 * np.cos(np.radians(2.0)) - 0.005 * np.cos(np.radians(2.0))
    assert e2_record.true_com_in_frame(np.array([0.3, 0.5, 0.03]), np.radians(20.0), 0.030,
                                       off) == pytest.approx(expected, abs=1e-12)
