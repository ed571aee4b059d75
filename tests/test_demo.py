"""The demo's chain (explore -> learn -> re-arrange -> recognise) and the exploration
command, on small budgets, with their files, Rerun recordings and bad-input messages."""

from __future__ import annotations

import csv
import json
import re

import pytest
from rerun.chunk import RrdReader

from tactgp.config import compose_config
from tactgp.demo import main
from tactgp.recording import (
    EXPLORATION_ENTITY,
    LEARNING_ENTITY,
    LOCALISATION_ENTITY,
    RECOGNITION_ENTITY,
    TOTAL_VARIANCE_ENTITY,
    direction_entity,
)
from tactgp.tasks.from_config import run_exploration

SMALL = ["explore.budget_x=3", "explore.budget_y=2"]
#: Three objects far apart, their length along X or Y: small explorations localise them.
SCENE = """name: three_apart
objects:
- name: foam_block
  position: [0.16, 0.22]
  yaw: 0.0
- name: plastic_box
  position: [0.47, 0.50]
  yaw: 1.5707963
- name: wood_block
  position: [0.18, 0.78]
  yaw: 0.0
"""


def _entities(path) -> set[str]:
    return {c.entity_path.lstrip("/") for c in RrdReader(path).stream()}


def test_exploration_command_localises_and_reports(tmp_path) -> None:
    cfg = compose_config([*SMALL, f"run.dir={tmp_path}"])
    scene, result, report, rrd = run_exploration(cfg, tmp_path, show_progress=False)
    # 6 + 4 + 6 + 4 initial probes and 3 + 2 + 3 + 2 chosen ones
    assert result.n_probes == 30 and report["n_probes"] == 30
    assert report["n_true"] == 5 == len(scene.objects)
    for name in ("localisation.json", "point_cloud.csv", "total_variance.csv", "scene.yaml",
                 "config.yaml", "run.rrd"):
        assert (tmp_path / name).is_file(), name
    entities = _entities(rrd)
    for d in map(direction_entity, ("X+", "Y-", "X-", "Y+")):
        assert f"{EXPLORATION_ENTITY}/{d}/variance" in entities
        assert f"{TOTAL_VARIANCE_ENTITY}/{d}/reference" in entities
    assert f"{LOCALISATION_ENTITY}/points" in entities
    assert (f"{LOCALISATION_ENTITY}/boxes" in entities) == bool(report["objects"])


def test_demo_runs_the_whole_chain(tmp_path, capsys) -> None:
    """Explore, learn (press and slide: the CoM search is covered by the slow test),
    re-arrange, explore again and discriminate; summary, files and beliefs in the .rrd."""
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    run = tmp_path / "run"
    main([f"scene.file={scene}", "explore.budget_x=12", "explore.budget_y=8",
          "learn.properties=[stiffness,texture]", "learn.budget=8", "recognise.max_actions=3",
          f"run.dir={run}"])
    out = capsys.readouterr().out
    assert "objects right (accuracy" in out and "Rerun recording" in out
    summary = json.loads((run / "summary.json").read_text())
    learning = json.loads((run / "learning.json").read_text())
    assert len(summary["learned"]) >= 2
    assert len(learning["samples"]) == 8 - 2 * (3 - len(summary["learned"]))
    assert learning["n_start"] == 2 * len(summary["learned"])
    rows = list(csv.DictReader((run / "decisions.csv").open()))
    assert {r["true_object"] for r in rows} >= {"foam_block", "plastic_box", "wood_block"}
    for r in rows:
        if r["decision"]:
            assert 1 <= int(r["steps"]) <= 3
            assert set(r["actions"].split()) <= {"stiffness", "texture"}
    for r in summary["decisions"]:
        if r.get("steps"):   # what recognition saw and believed, step by step
            assert [o["property"] for o in r["observations"]] == r["actions"].split()
            assert len(r["beliefs"]) == r["steps"] + 1
            assert max(r["beliefs"][-1]) == pytest.approx(r["belief"], abs=1e-4)
    scored = [r for r in summary["decisions"] if r["true_object"]]
    assert summary["accuracy"] == pytest.approx(
        sum(r["correct"] for r in scored) / len(scored))
    learn_entities = _entities(run / "learn" / "run.rrd")
    assert f"{LEARNING_ENTITY}/mean_entropy" in learn_entities
    rec_entities = _entities(run / "recognise" / "run.rrd")
    decided = [r for r in rows if r["decision"]]
    assert decided
    j = decided[0]["object"]
    assert f"{RECOGNITION_ENTITY}/object_{j}/actions" in rec_entities
    assert any(e.startswith(f"{RECOGNITION_ENTITY}/object_{j}/") and e.endswith(
        decided[0]["decision"]) for e in rec_entities)
    for phase in ("learn", "recognise"):
        assert (run / phase / "localisation.json").is_file()


def _one_line_error(capsys, argv: list[str]) -> str:
    """The demo's stderr for ``argv``: it must exit with status 2 and print one line."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("tactgp-demo: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize(("override", "message"), [
    (["explore.tau=-1"], r"tau must be >= 0.*-1"),
    (["explore.budget_y=0"], r"budget for Y- must be a positive number of probes, got 0"),
    (["explore.initial_grid_x=[3]"], r"initial_grid_x must be \[M, N\]"),
    (["scene.file=/nonexistent/scene.yaml"], r"scene file '/nonexistent/scene.yaml' does not"),
    (["workspace.step_xy=2.0"], r"step_xy = 2.0 m is larger than the workspace"),
    (["acquisition/probe=nope"], r"unknown option 'nope' for acquisition/probe"),
    (["learn.budget=14"], r"learn.budget must be an integer >= the 15 one-shot start "
                          r"samples \(3 properties x 5 objects\), got 14"),
    (["recognise.threshold=1.5"], r"recognise.threshold must be in \(0, 1\), got 1.5"),
    (["recognise.non_target_threshold=0"],
     r"recognise.non_target_threshold must be in \(0, 1\), got 0"),
    (["recognise.max_actions=0"], r"recognise.max_actions must be an integer >= 1, got 0"),
    (["recognise.task=target_search", "recognise.target=glass_block"],
     r"recognise.target 'glass_block' is not among the objects to learn"),
    (["recognise.task=search"], r"recognise.task must be one of"),
    (["learn.texture_descriptor=fft"], r"learn.texture_descriptor must be one of"),
    (["robot.join_pieces=maybe"], r"robot.join_pieces must be true or false, got 'maybe'"),
    (["recognise.layout_seed=-3"],
     r"recognise.layout_seed must be a non-negative integer or null .*got -3"),
    (["learn.com_gamma=abc"], r"learn.com_gamma must be a number in \[-1, 1\].*got 'abc'"),
    (["learn.com_gamma=0.8"],
     r"recognise.calibration 'pool' was fitted on eta at com_gamma 0.9, got learn.com_gamma"),
    (["recognise.calibration=platt"], r"calibration must be one of none, temperature"),
    (["localisation.method=kmeans"],
     r"localisation.method must be 'tactile' or 'paper', got 'kmeans'"),
])
def test_demo_bad_input_exits_with_one_message(tmp_path, capsys, override, message) -> None:
    assert re.search(message, _one_line_error(capsys, [*override, f"run.dir={tmp_path}"]))


def test_malformed_scene_file_is_one_clear_error(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("objects:\n  - name: foam_block\n    position: [0.3\n")
    err = _one_line_error(capsys, [f"scene.file={bad}", f"run.dir={tmp_path}"])
    assert re.search(r"bad\.yaml", err)
