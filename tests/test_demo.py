"""The demo runs on defaults (with small budgets here) and writes its run folder."""

from __future__ import annotations

import json

import pytest
from rerun.chunk import RrdReader

from tactgp.demo import main
from tactgp.logging import (
    EXPLORATION_ENTITY,
    LOCALISATION_ENTITY,
    TOTAL_VARIANCE_ENTITY,
    direction_entity,
)

SMALL = ["explore.budget_x=3", "explore.budget_y=2"]


def test_demo_explores_localises_and_reports(tmp_path, capsys) -> None:
    main([*SMALL, f"run.dir={tmp_path}"])
    out = capsys.readouterr().out
    assert "probes in" in out and "Rerun recording" in out
    report = json.loads((tmp_path / "localisation.json").read_text())
    # 6 + 4 + 6 + 4 initial probes and 3 + 2 + 3 + 2 chosen ones
    assert report["n_probes"] == 30
    assert report["n_true"] == 5
    for name in ("point_cloud.csv", "total_variance.csv", "scene.yaml", "config.yaml",
                 "run.rrd"):
        assert (tmp_path / name).is_file(), name
    entities = {c.entity_path.lstrip("/") for c in RrdReader(tmp_path / "run.rrd").stream()}
    for d in map(direction_entity, ("X+", "Y-", "X-", "Y+")):
        assert f"{EXPLORATION_ENTITY}/{d}/variance" in entities
        assert f"{TOTAL_VARIANCE_ENTITY}/{d}/reference" in entities
    assert f"{LOCALISATION_ENTITY}/points" in entities
    assert (f"{LOCALISATION_ENTITY}/boxes" in entities) == bool(report["objects"])


@pytest.mark.parametrize(("override", "message"), [
    ("explore.tau=-1", r"tau must be >= 0.*-1"),
    ("explore.budget_y=0", r"budget for Y- must be a positive number of probes, got 0"),
    ("explore.initial_grid_x=[3]", r"initial_grid_x must be \[M, N\]"),
    ("scene.file=/nonexistent/scene.yaml", r"scene file '/nonexistent/scene.yaml' does not"),
    ("workspace.step_xy=2.0", r"step_xy = 2.0 m is larger than the workspace"),
    ("acquisition/probe=nope", r"unknown option 'nope' for acquisition/probe"),
])
def test_demo_bad_input_exits_with_one_message(tmp_path, override, message) -> None:
    with pytest.raises(SystemExit, match=message):
        main([override, f"run.dir={tmp_path}"])


def test_malformed_scene_file_is_one_clear_error(tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("objects:\n  - name: foam_block\n    position: [0.3\n")
    with pytest.raises(SystemExit, match=r"tactgp demo: .*bad\.yaml"):
        main([f"scene.file={bad}", f"run.dir={tmp_path}"])
