"""The reports' statement of tuning and reported data (tactgp/experiments/data_roles.py)."""

from __future__ import annotations

from pathlib import Path

from tactgp.experiments import data_roles as dr


def _recording(folder: Path, seed: int) -> Path:
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(f"seed: {seed}\ne2:\n  repetitions: 3\n")
    return folder


def test_seed_span_joins_a_contiguous_run_and_lists_the_rest() -> None:
    assert dr.seed_span(range(200, 230)) == "200-229"
    assert dr.seed_span([3, 1, 2]) == "1-3"
    assert dr.seed_span([0, 4]) == "0, 4"
    assert dr.seed_span([]) == "none"


def test_e1_seeds_are_flagged_only_where_they_are_tuning_seeds() -> None:
    assert dr.e1_overlap(range(200, 230)) == []
    assert dr.e1_overlap([28, 29, 30, 200]) == ["E1 scenario seeds 28, 29"]
    note = dr.data_note("E1 scenario seeds 0-29", dr.e1_overlap(range(30)))
    assert "**the data it scores are tuning data** (E1 scenario seeds 0-29)" in note
    assert "disjoint" not in note


def test_e2_pool_seed_is_tuning_data_and_the_test_set_is_not() -> None:
    assert dr.e2_overlap(0) == []
    assert dr.e2_overlap(1) == ["the recording is E2 with seed 1, E3's pool"]
    assert dr.data_note("x", []).endswith("the data it scores are disjoint from the tuning "
                                          "data.")


def test_replay_note_reads_the_recordings_seeds(tmp_path) -> None:
    test = _recording(tmp_path / "test", 0)
    pool = _recording(tmp_path / "pool", 1)
    note = dr.replay_note(test, pool, observations="test_set", groups_seed=0,
                          layout_seeds=[5000, 7000])
    assert f"trained on `{pool}` (E2 recorded with seed 1, the training pool)" in note
    assert f"scored on `{test}` (E2 recorded with seed 0)" in note
    assert "2 layouts with derived seeds (5000..7000)" in note
    assert note.endswith("disjoint from the tuning data.")


def test_replay_note_flags_scoring_on_the_pool_or_on_tuning_layouts(tmp_path) -> None:
    test = _recording(tmp_path / "test", 0)
    pool = _recording(tmp_path / "pool", 1)
    on_pool = dr.replay_note(test, pool, observations="pool")
    assert "the observations are the training pool itself" in on_pool
    assert f"scored on `{pool}` (E2 recorded with seed 1)" in on_pool
    clash = dr.replay_note(test, pool, observations="test_set", layout_seeds=[3, 120, 9999])
    assert "layout seeds 3, 120 are E1's or the demo's tuning seeds" in clash
    same = _recording(tmp_path / "same", 1)
    both = dr.replay_note(same, pool, observations="test_set")
    assert "the scoring set is E2 with seed 1, E3's pool" in both
    assert "the scoring set was recorded with the pool's seed" in both


def test_a_recording_without_config_says_its_seed_is_unknown(tmp_path) -> None:
    pool = _recording(tmp_path / "pool", 1)
    (tmp_path / "bare").mkdir()
    assert dr.recorded_seed(tmp_path / "bare") is None
    note = dr.replay_note(tmp_path / "bare", pool, observations="test_set")
    assert "(E2 recorded with seed unknown (no config.yaml))" in note


def test_e3_names_the_classifiers_kernel_from_its_config() -> None:
    from tactgp.experiments.e3_report import _kernel_words

    two = ("two-scale kernel on standardised features: an RBF plus a fine RBF of "
           "lengthscale 0.0005 whose outputscale is chosen per class by the evidence among "
           "[0.0, 1.0, 8.0]; docs/method.md section 3")
    assert _kernel_words({"classifier": {"fine_lengthscale": 0.0005,
                                         "fine_outputscales": [0.0, 1.0, 8.0]}}) == two
    assert _kernel_words({"classifier": {}}) == two     # the model's defaults
    assert _kernel_words({"classifier": {"fine_outputscales": [0.0]}}) == \
        "RBF kernel on standardised features"
    assert _kernel_words({"classifier": {"hyperparameters": "fixed"}}) == \
        "RBF kernel on standardised features"
    assert "whose outputscale is fixed at [2.0]" in _kernel_words(
        {"classifier": {"hyperparameters": "fixed", "fine_outputscale": 2.0}})
