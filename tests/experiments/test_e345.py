"""Smoke tests of experiments E3, E4, E5 (tactgp.experiments.e3, e4, e5, pool).

Each experiment runs end to end on a tiny slice of recorded robot outcomes into a
temporary folder, and a rerun skips the finished jobs. The recordings are E3's training
pool (``docs/results/e3/pool``, recorded by tactgp-e2) when it exists, its first
repetitions serving as the test set and later ones as the pool; without it, a tiny pool
is recorded here with the robot by E2 (about 45 s instead of under 10 s).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tactgp.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
RECORDED_POOL = ROOT / "docs" / "results" / "e3" / "pool"
#: Objects recorded when no pool exists (4: a group of 3 and one never learned).
FALLBACK_OBJECTS = ["foam_block", "rubber_block", "wood_block", "metal_bar"]
#: Small explorations of the re-arranged layouts (E1 budgets are 60 / 40 per direction).
SMALL_EXPLORATION = "['explore.budget_x=6','explore.budget_y=4']"


@pytest.fixture(scope="module")
def scripts():
    """The experiments' modules."""
    from tactgp.experiments import e3, e4, e5, pool

    return {"pool": pool, "e3": e3, "e4": e4, "e5": e5}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> Path:
    """A folder with a features table of recorded outcomes (>= 6 repetitions)."""
    if (RECORDED_POOL / "features.npz").is_file():
        return RECORDED_POOL
    from tactgp.experiments import e2

    out = tmp_path_factory.mktemp("recorded")
    assert e2.main([
        "seed=5", f"e2.out_dir={out}", f"e2.objects=[{','.join(FALLBACK_OBJECTS)}]",
        "e2.repetitions=6", "e2.workers=1", "e2.com.max_lifts=2", "e2.publish=none",
        "e2.stage=record"]) == 0
    assert e2.main([
        "seed=5", f"e2.out_dir={out}", f"e2.objects=[{','.join(FALLBACK_OBJECTS)}]",
        "e2.repetitions=6", "e2.workers=1", "e2.com.max_lifts=2", "e2.publish=none",
        "e2.stage=table"]) == 0
    return out / "report"


@pytest.fixture(scope="module")
def tiny(recordings: Path, tmp_path_factory) -> list[str]:
    """Overrides for tiny runs: 2 groups of 3 objects, short budgets, 1 worker. Test
    repetitions 0-3 and pool repetitions 4-9: in the pool of 2026-12-23 every object has
    a repetition with all three actions valid in each range (in 0-1 rubber_bar_ribbed has
    none)."""
    out = tmp_path_factory.mktemp("e345")
    return [
        f"e3.test_set={recordings}", f"e3.pool={recordings}", "e3.test_reps=[0,4]",
        "e3.pool_reps=[4,10]", "e3.require_same_settings=false", "e3.test_shards=null",
        "e3.pool_shards=null",
        "e3.groups=2", "e3.group_size=3", "e3.repetitions=1", "e3.budget=11",
        "e3.single_property_runs=1", "e3.single_property_budget=5", "e3.workers=1",
        f"e3.out_dir={out / 'runs_e3'}", f"e3.results_dir={out / 'res_e3'}",
        "e4.trials=1", "e4.workers=1", f"e4.out_dir={out / 'runs_e4'}",
        f"e4.results_dir={out / 'res_e4'}",
        f"e4.layout_overrides={SMALL_EXPLORATION}",
        "e5.trials=1", "e5.n_unknown=1", "e5.workers=1", f"e5.out_dir={out / 'runs_e5'}",
        f"e5.results_dir={out / 'res_e5'}",
        f"e5.layout_overrides={SMALL_EXPLORATION}",
    ]


def _only(tiny: list[str], *prefixes: str) -> list[str]:
    return [o for o in tiny if o.split(".")[0] in prefixes]


def _mtimes(folder: Path) -> dict[str, float]:
    """The finished jobs of a sweep's ``jobs/`` folder, with their results' times."""
    return {p.parent.name: p.stat().st_mtime_ns for p in sorted(folder.glob("*/result.json"))
            if (p.parent / "job.json").is_file()}


def test_pool_sampler_draws_without_replacement(scripts, recordings: Path) -> None:
    table = scripts["pool"].FeatureTable.load(recordings, reps=(2, 6))
    lab = table.labels[0]
    n = len(table.features[table.object_names[lab]]["stiffness"])
    sampler = scripts["pool"].PoolSampler(table, [lab], seed=3)
    first = [sampler(0, "stiffness") for _ in range(n)]
    reps = [d[2] for d in sampler.drawn]
    assert sorted(reps) == sorted(set(reps)) and sampler.reused == 0
    assert all(2 <= r < 6 for r in reps)
    sampler(0, "stiffness")  # the pool of this pair is spent: reused, and counted
    assert sampler.reused == 1
    again = scripts["pool"].PoolSampler(table, [lab], seed=3)
    np.testing.assert_array_equal(np.stack(first),
                                  np.stack([again(0, "stiffness") for _ in range(n)]))


def test_e3_tiny_run_writes_results_and_resumes(scripts, tiny, capsys) -> None:
    e3 = scripts["e3"]
    argv = _only(tiny, "e3")
    assert e3.main(argv) == 0
    settings = e3.make_settings(argv)
    jobs = Path(settings["out_dir"]) / "jobs"
    # 2 groups x 1 repetition x 3 strategies, and 3 properties x 1 run x 3 strategies.
    assert len(_mtimes(jobs)) == 6 + 9
    rec = json.loads((jobs / "all__g00__r0__atol" / "result.json").read_text())
    assert rec["n_samples"] == list(range(9, 12)) and len(rec["accuracy"]) == 3
    assert len(rec["samples"]) == 11 and rec["retune_every"] == 1
    single = json.loads((jobs / "texture__g00__r0__uniform" / "result.json").read_text())
    assert single["n_samples"] == [3, 4, 5]
    assert {s[1] for s in single["samples"]} == {"texture"}
    res = Path(settings["out_dir"]) / "report"
    assert not Path(settings["results_dir"]).exists()  # a small run publishes nothing
    for name in ("report.md", "curves.csv", "summary.csv", "fig11_accuracy.png",
                 "fig13_single_property.png"):
        assert (res / name).is_file(), name
    assert "Replayed outcomes" in (res / "report.md").read_text()

    before = _mtimes(jobs)
    capsys.readouterr()
    assert e3.main(argv) == 0
    assert "15 of 15 jobs already done" in capsys.readouterr().out
    assert _mtimes(jobs) == before


def test_e4_tiny_run_writes_results_and_resumes(scripts, tiny, capsys) -> None:
    e4 = scripts["e4"]
    argv = _only(tiny, "e3", "e4")
    e3 = scripts["e3"]
    assert e3.main(_only(tiny, "e3")) == 0  # E4 checks its models against these
    assert e4.main(argv) == 0
    settings = e4.make_settings(argv)
    jobs = Path(settings["out_dir"]) / "jobs"
    assert sorted(_mtimes(jobs)) == ["g00", "g01"]
    rec = json.loads((jobs / "g00" / "result.json").read_text())
    assert rec["model_matches_e3"] is True
    # 3 objects x 1 trial x 2 belief updates x 3 selectors
    assert len(rec["rows"]) == 18
    # the re-arranged layout was explored and localised first: a missed object is wrong
    layout = json.loads((jobs / "g00" / "layouts" / "g00.json").read_text())
    assert sorted(layout["objects"]) == sorted(rec["objects"])
    for r in rec["rows"]:
        found = layout["objects"][rec["objects"][r["object"]]]["localised"]
        assert r["localised"] == found
        assert (1 <= r["steps"] <= 7) if found else (r["steps"] == 0 and not r["correct"])
    res = Path(settings["out_dir"]) / "report"
    for name in ("report.md", "summary.csv", "decisions.csv", "fig15_17_discrimination.png"):
        assert (res / name).is_file(), name

    before = _mtimes(jobs)
    capsys.readouterr()
    assert e4.main(argv) == 0
    assert "2 of 2 jobs already done" in capsys.readouterr().out
    assert _mtimes(jobs) == before


def test_e5_tiny_run_writes_results_and_resumes(scripts, tiny, capsys) -> None:
    e5 = scripts["e5"]
    argv = _only(tiny, "e3", "e5")
    assert e5.main(argv) == 0
    settings = scripts["e4"].make_settings(argv, experiment="e5")
    jobs = Path(settings["out_dir"]) / "jobs"
    rec = json.loads((jobs / "g01" / "result.json").read_text())
    # 1 trial x 2 updates x 3 selectors, each examining 2 kept + 1 unknown objects.
    assert len(rec["rows"]) == 18
    layout = json.loads((jobs / "g01" / "layouts" / "g01_t0.json").read_text())
    assert sorted(layout["objects"]) == sorted({r["object"] for r in rec["rows"]})
    for r in rec["rows"]:
        assert r["localised"] == layout["objects"][r["object"]]["localised"]
        if not r["localised"]:
            assert r["steps"] == 0 and not r["correct"]
    for update in ("corrected", "paper"):
        rows = [r for r in rec["rows"] if r["update"] == update and r["selector"] == "cmum"]
        assert sorted(r["kind"] for r in rows) == ["known", "target", "unknown"]
        unknown = next(r for r in rows if r["kind"] == "unknown")["object"]
        assert unknown not in rec["objects"]
    res = Path(settings["out_dir"]) / "report"
    for name in ("report.md", "summary.csv", "decisions.csv", "fig18_target_search.png"):
        assert (res / name).is_file(), name

    before = _mtimes(jobs)
    capsys.readouterr()
    assert e5.main(argv) == 0
    assert "2 of 2 jobs already done" in capsys.readouterr().out
    assert _mtimes(jobs) == before


def test_e5_target_prior_setting() -> None:
    from tactgp.experiments.e5 import prior_target

    assert prior_target({"prior_target": "one_in_workspace"}, 5) == pytest.approx(0.2)
    assert prior_target({"prior_target": 0.5}, 5) == 0.5
    assert prior_target({}, 4) == 0.5
    for bad in ("half", 1.5, True):
        with pytest.raises(ConfigError, match=r"e5\.prior_target must be .* got"):
            prior_target({"prior_target": bad}, 5)
