"""Smoke test of tactgp.experiments.e_hard: a tiny run, its files, resuming, and the
prefix rule (a checkpoint of k probes per direction is the exploration a budget of k would make)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pytest

from tactgp.errors import ConfigError, SceneError
from tactgp.robot.objects import load_catalogue
from tactgp.robot.scene import validate
from tactgp.tasks.scene_families import (
    PAIR_GAP_RANGE,
    family_scene,
    min_pair_gaps,
)


@pytest.fixture(scope="module")
def e_hard():
    from tactgp.experiments import e_hard

    return e_hard


def test_tiny_run_writes_one_file_per_job_resumes_and_reports(e_hard, tmp_path: Path,
                                                               capsys) -> None:
    out = tmp_path / "hard"
    argv = ["hard.quick=true", "hard.families=[touching]",
            "hard.strategies=[max_variance,boundary_entropy]", "hard.checkpoint_every=8",
            "hard.workers=1", f"hard.out_dir={out}", "hard.publish=none"]
    assert e_hard.main(argv) == 0
    files = sorted((out / "jobs").glob("*/result.json"))
    assert [p.parent.name for p in files] == ["touching_s100_boundary_entropy",
                                              "touching_s100_max_variance"]
    for p in files:
        r = json.loads(p.read_text())
        assert r["split"] == "heldout" and r["seed"] == 100
        # quick: 4 chosen probes per direction after the 6 / 4 initial grids
        assert r["n_probes"] == 6 + 4 + 6 + 4 + 4 * 4
        # checkpoints after 0, 2 and 4 chosen probes per direction (every 8 probes)
        assert [c["n_probes"] for c in r["checkpoints"]] == [20, 28, 36]
        assert r["checkpoints"][-1] == r["final"]
        for d in ("X+", "Y-", "X-", "Y+"):
            assert len(r["directions"][d]["stop_statistic"]) == 5
        stop = r["stops"]["0.02"]
        assert 20 <= stop["n_probes"] <= 36
        assert r["final"]["n_true"] == 5
        # the study localises with the re-cut, and scores its full budget without it too
        assert r["localisation"]["recut"] is True
        assert r["final_without_recut"]["n_probes"] == r["final"]["n_probes"]
        assert r["final_without_recut"]["n_true"] == 5
    rep = out / "report"
    for name in ("curves_touching.png", "report.md", "summary.csv", "curves.csv",
                 "summary.json"):
        assert (rep / name).is_file(), name
    capsys.readouterr()
    mtimes = [p.stat().st_mtime_ns for p in files]
    assert e_hard.main(argv) == 0
    assert "2 of 2 jobs already done" in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in files] == mtimes
    assert "without re-cut: scenarios" in (rep / "report.md").read_text()

    # the prefix rule: the checkpoint after 2 chosen probes per direction localises what
    # an exploration with a budget of 2 finds
    small = tmp_path / "small"
    assert e_hard.main(["hard.seeds=[100]", "hard.families=[touching]",
                        "hard.strategies=[boundary_entropy]", "explore.budget_x=2",
                        "explore.budget_y=2", "hard.workers=1", f"hard.out_dir={small}",
                        "hard.publish=none", "hard.stage=run"]) == 0
    two = json.loads((small / "jobs" / "touching_s100_boundary_entropy" / "result.json")
                     .read_text())
    four = json.loads(files[0].read_text())
    for d in ("X+", "Y-", "X-", "Y+"):
        n = len(two["directions"][d]["order"])
        assert two["directions"][d]["order"] == four["directions"][d]["order"][:n]
    assert two["final"] == four["checkpoints"][1]


def test_settings_are_checked(e_hard, tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        e_hard.main(["hard.families=[pairs]", f"hard.out_dir={tmp_path}"])
    assert exc.value.code == 2
    from tactgp.config import compose_config

    cfg = compose_config(["+experiment=hard", "hard.split=tuning", "hard.seeds=[105]"])
    with pytest.raises(ConfigError, match=r"may not use held-out seeds 100\.\.129"):
        e_hard.settings_from(cfg)
    from tactgp.experiments.runner import Plan, check_settings

    def plan(settings) -> Plan:
        return Plan(out=tmp_path / "mix", jobs=[], settings=asdict(settings),
                    merge=("seeds", "strategies", "families"))

    with pytest.raises(ConfigError, match="other settings"):
        check_settings(plan(e_hard.Settings(["e1"], ["raster"], [100])), "hard")
        check_settings(plan(e_hard.Settings(["e1"], ["raster"], [100], split="tuning")),
                       "hard")


@pytest.mark.parametrize("family", ["e1", "close_pairs", "touching"])
def test_families_are_deterministic_and_valid(family: str) -> None:
    catalogue = load_catalogue()
    a, b = (family_scene(family, catalogue, 7) for _ in range(2))
    assert a.to_dict()["objects"] == b.to_dict()["objects"]
    assert len(a.objects) == 5
    validate(a, catalogue, min_gap=0.0)
    gaps = sorted(min_pair_gaps(a, catalogue))
    if family == "e1":
        assert gaps[0] >= 0.02
    if family == "close_pairs":
        # two pairs: four objects whose nearest neighbour is 5-30 mm away, one alone
        assert PAIR_GAP_RANGE[0] - 1e-9 <= gaps[0] and gaps[3] <= PAIR_GAP_RANGE[1] + 1e-9
        assert gaps[4] >= 0.04
    if family == "touching":
        # seed 7 pushes its second object against its first: 0.1 mm apart (TOUCH_GAP),
        # plus the edge of the footprint polygons' exact distance
        assert gaps[0] == pytest.approx(gaps[1]) and gaps[0] < 1e-3 and gaps[2] > 0.02


def test_unknown_family_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown scene family 'pairs'; valid: e1, "
                                          "close_pairs, touching"):
        family_scene("pairs", load_catalogue(), 0)
    with pytest.raises(SceneError, match="close pairs need"):
        from tactgp.tasks.scene_families import close_pairs_scene

        close_pairs_scene(load_catalogue(), 0, n_pairs=3)


@pytest.mark.parametrize("workspace", [[], ["workspace.z_levels=[0.015,0.03,0.045,0.06,0.075]"]],
                         ids=["paper_grid", "five_levels"])
def test_stop_grid_recomputes_the_recorded_stop_offline(e_hard, tmp_path: Path,
                                                        workspace: list) -> None:
    """Also on a workspace of its own (five probe levels: 125 / 80 candidates a plane),
    which the stored job's overrides name."""
    out = tmp_path / "tuning"
    common = ["hard.split=tuning", "hard.quick=true", "hard.families=[e1]",
              "hard.strategies=[max_variance]", "hard.stop_grid=[0.02,0.5]",
              "hard.workers=1", f"hard.out_dir={out}", "hard.publish=none", *workspace]
    assert e_hard.main([*common, "hard.stage=run"]) == 0
    job = json.loads((out / "jobs" / "e1_s200_max_variance" / "result.json").read_text())
    assert job["split"] == "tuning" and set(job["stops"]) == {"0.02", "0.5"}
    assert e_hard.main([*common, "hard.stage=stop_grid", "hard.stop_z_grid=[1.0]"]) == 0
    import csv

    with open(out / "report" / "stop_grid.csv") as f:
        rows = {float(r["threshold"]): r for r in csv.DictReader(f)}
    # the recorded statistic used the config's classifier (Z length scale 1.0): recomputed
    # offline, the stop falls on the same probe
    for t in (0.02, 0.5):
        assert float(rows[t]["probes_mean"]) == job["stops"][f"{t:g}"]["n_probes"]
        assert int(rows[t]["localised"]) == int(job["stops"][f"{t:g}"]["localised"])


def test_the_report_names_the_full_grids_own_size():
    from tactgp.experiments.e_hard_report import full_grid_note

    rows = [{"strategy": "full_grid", "n_probes": 410}, {"strategy": "ivr", "n_probes": 220}]
    assert "all 410 start positions" in full_grid_note(rows)
    assert full_grid_note(rows[1:]) == ""
