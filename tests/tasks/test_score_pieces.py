"""The chain's scoring of a true object whose cluster was found to be a piece of another
(tactgp.tasks.chain._score_pieces)."""

from __future__ import annotations

from tactgp.tasks import chain


def _row(j, truth, decision, correct, steps=2):
    return {"object": j, "true_object": truth, "localised": True, "within_tolerance": False,
            "decision": decision, "steps": steps, "correct": correct}


def _discrimination(row, truth):
    return row["decision"] == truth


def test_a_piece_is_scored_by_the_unmatched_cluster_it_belongs_to():
    rows = [_row(0, "glass_block", "glass_block", True),
            _row(1, None, "plastic_box", False),
            _row(2, "plastic_box", None, False, steps=0)]
    chain._score_pieces(rows, {2: 1}, _discrimination, [], show=False)
    assert rows[1]["true_object"] == "plastic_box" and rows[1]["correct"] is True
    assert rows[1]["scored_for"] == 2
    assert rows[2]["true_object"] is None and rows[2]["piece_of"] == 1
    assert rows[2]["piece_true_object"] == "plastic_box"
    assert [r["correct"] for r in rows if r["true_object"] is not None] == [True, True]


def test_a_wrong_decision_on_the_whole_stays_wrong():
    rows = [_row(0, None, "rubber_mat", False), _row(1, "plastic_box", None, False, 0)]
    chain._score_pieces(rows, {1: 0}, _discrimination, [], show=False)
    assert rows[0]["true_object"] == "plastic_box" and rows[0]["correct"] is False


def test_a_piece_of_another_true_object_is_not_moved():
    """Two true objects: the piece's object was not decided; nothing is re-scored."""
    rows = [_row(0, "metal_bar", "metal_bar", True), _row(1, "plastic_box", None, False, 0)]
    chain._score_pieces(rows, {1: 0}, _discrimination, [], show=False)
    assert rows[0]["true_object"] == "metal_bar" and rows[0]["correct"] is True
    assert rows[1]["true_object"] == "plastic_box" and rows[1]["correct"] is False
    assert rows[1]["piece_of"] == 0


def test_target_search_judges_the_whole_for_the_piece():
    def judge(row, truth):
        return row["steps"] > 0 and (row["decision"] == "target") == (truth == "glass_block")

    rows = [_row(0, None, "non-target", False), _row(1, "sponge_bar", None, False, 0)]
    rows[0]["unknown"] = False
    chain._score_pieces(rows, {1: 0}, judge, ["sponge_bar"], show=False)
    assert rows[0]["correct"] is True and rows[0]["unknown"] is True
