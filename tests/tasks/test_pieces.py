"""Joining two clusters one object runs through (tactgp/tasks/pieces.py): which pairs are
candidates (geometry alone), and on the simulated robot that a bar localised as two
pieces is joined into a box that covers it while two objects end to end are not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ObjectEstimate
from tactgp.tasks import pieces
from tactgp.tasks.pieces import candidate, join_pieces


def _box(x: float, y: float, length: float, width: float, yaw_deg: float,
         height: float = 0.06) -> ObjectEstimate:
    return ObjectEstimate(centre=np.array([x, y, height / 2]),
                          size=np.array([length, width, height]), yaw=math.radians(yaw_deg))


def test_collinear_boxes_are_candidates_with_their_gap_and_joined_length() -> None:
    a, b = _box(0.2, 0.5, 0.10, 0.04, 0.0), _box(0.35, 0.5, 0.08, 0.04, 180.0)
    theta, gap, length = candidate(a, b)
    assert theta == pytest.approx(0.0, abs=1e-12)
    assert gap == pytest.approx(0.15 - 0.05 - 0.04)
    assert length == pytest.approx(0.15 + 0.05 + 0.04)


def test_parallel_far_misaligned_or_too_long_pairs_are_not_candidates() -> None:
    a = _box(0.2, 0.5, 0.10, 0.04, 0.0)
    assert candidate(a, _box(0.2, 0.57, 0.10, 0.04, 0.0)) is None       # side by side
    assert candidate(a, _box(0.42, 0.5, 0.10, 0.04, 0.0)) is None       # gap 120 mm
    assert candidate(a, _box(0.34, 0.5, 0.10, 0.04, 30.0)) is None      # 30 degrees off
    assert candidate(a, _box(0.45, 0.5, 0.30, 0.04, 0.0)) is None       # 450 mm joined
    assert candidate(a, _box(0.34, 0.5, 0.10, 0.04, 0.0, height=0.09)) is None  # taller


def test_a_nearly_square_piece_has_no_axis_to_check() -> None:
    a = _box(0.2, 0.5, 0.10, 0.04, 0.0)
    square = _box(0.32, 0.5, 0.03, 0.025, 60.0)
    assert candidate(a, square) is not None
    assert candidate(a, _box(0.32, 0.5, 0.06, 0.025, 60.0)) is None


def test_the_gap_bounds_are_as_documented() -> None:
    a = _box(0.2, 0.5, 0.10, 0.04, 0.0)
    # facing ends exactly MAX_GAP apart: still a candidate; 1 mm more: not
    at = candidate(a, _box(0.2 + 0.05 + pieces.MAX_GAP + 0.05, 0.5, 0.10, 0.04, 0.0))
    assert at is not None and at[1] == pytest.approx(pieces.MAX_GAP)
    assert candidate(a, _box(0.2 + 0.05 + pieces.MAX_GAP + 0.051, 0.5, 0.10, 0.04, 0.0)) \
        is None


BAR = "plastic_bar_fine"   # 220 x 40 x 60 mm


def test_a_bar_localised_as_two_pieces_is_joined_over_its_length() -> None:
    robot = TactileRobot(Scene([PlacedObject(BAR, (0.32, 0.5), 0.6)]), seed=0)
    true = robot.true_estimate(BAR)
    u = np.array([math.cos(true.yaw), math.sin(true.yaw), 0.0])
    n = np.array([-u[1], u[0], 0.0])
    # one piece 100 mm long centred 45 mm towards +u (and 4 mm off the axis, 8 degrees
    # off), a 60 x 15 mm sliver near the other end: the localisation's kind of split
    a = ObjectEstimate(centre=true.centre + 0.045 * u + 0.004 * n,
                       size=np.array([0.10, 0.03, 0.06]), yaw=true.yaw + math.radians(8))
    b = ObjectEstimate(centre=true.centre - 0.07 * u - 0.006 * n,
                       size=np.array([0.06, 0.015, 0.06]), yaw=true.yaw)
    out, joins = join_pieces(robot, [a, b])
    assert len(joins) == 1 and out[1] is None
    j = joins[0].estimate
    assert joins[0].widths == pytest.approx([0.04] * 3, abs=0.002)
    v = np.array([math.cos(j.yaw), math.sin(j.yaw), 0.0])
    # the joined box runs from beyond the sliver's end to beyond the piece's
    lo = float(np.dot(j.centre - true.centre, v)) - j.size[0] / 2
    hi = float(np.dot(j.centre - true.centre, v)) + j.size[0] / 2
    assert lo <= -0.07 - 0.03 + 1e-9 and hi >= 0.045 + 0.05 - 1e-3
    # across: on the bar's axis within 2 mm, the touched width
    across = float(np.dot(j.centre - true.centre, np.array([-v[1], v[0], 0.0])))
    assert abs(across) < 0.002
    assert j.size[1] == pytest.approx(0.04, abs=0.002)
    assert robot.disturbances == []


@pytest.mark.parametrize("gap", [0.02, 0.03])
def test_two_objects_end_to_end_are_not_joined(gap: float) -> None:
    # glass_block (120 mm) and rubber_block (150 mm), both 50 mm wide, on one line; 20 mm
    # is E1's least gap, the fingertip dome's diameter
    scene = Scene([PlacedObject("glass_block", (0.25, 0.5), 0.0),
                   PlacedObject("rubber_block", (0.25 + 0.06 + gap + 0.075, 0.5), 0.0)])
    robot = TactileRobot(scene, seed=0)
    boxes = [robot.true_estimate("glass_block"), robot.true_estimate("rubber_block")]
    assert candidate(*boxes) is not None
    out, joins = join_pieces(robot, boxes)
    assert joins == [] and all(o is not None for o in out)
    assert robot.disturbances == []


def test_the_chain_reports_a_join_as_one_object_named_after_its_matched_piece(
        monkeypatch) -> None:
    from omegaconf import OmegaConf

    from tactgp.tasks import chain

    report = {"objects": [
        {**_box(0.1, 0.2, 0.1, 0.05, 0.0).to_dict(), "true_object": "glass_block",
         "within_tolerance": True},
        {**_box(0.3, 0.5, 0.1, 0.03, 0.0).to_dict(), "true_object": None},
        {**_box(0.45, 0.5, 0.06, 0.02, 0.0).to_dict(), "true_object": "metal_bar",
         "within_tolerance": False}], "n_clusters": 3}
    joined = _box(0.36, 0.5, 0.23, 0.04, 0.0)

    def fake(robot, estimates):
        out = list(estimates)
        out[1], out[2] = joined, None
        return out, [pieces.Join(kept=1, dropped=2, estimate=joined,
                                 widths=(0.04, 0.04, 0.041))]

    monkeypatch.setattr(chain, "join_pieces", fake)
    off = OmegaConf.create({"robot": {"join_pieces": False}})
    assert chain._join_pieces(off, None, report, False) == (report, [])
    on = OmegaConf.create({"robot": {"join_pieces": True}})
    out, records = chain._join_pieces(on, None, report, False)
    assert [o["true_object"] for o in out["objects"]] == ["glass_block", "metal_bar"]
    assert out["objects"][1]["size"] == pytest.approx([0.23, 0.04, 0.06])
    assert out["objects"][1]["within_tolerance"] is None and out["objects"][1]["joined"]
    assert records == [{"kept": 1, "dropped": 2, "estimate": joined.to_dict(),
                        "widths_mm": [40.0, 40.0, 41.0],
                        "true_objects": [None, "metal_bar"]}]
    assert len(report["objects"]) == 3 and "joined" not in report["objects"][1]


class _Touches:
    """A robot whose side touches read the given (width, shift across) in turn."""

    def __init__(self, readings) -> None:
        self.readings = list(readings)
        self.centres = []

    def touch_sides(self, est: ObjectEstimate):
        from types import SimpleNamespace

        width, shift = self.readings.pop(0)
        self.centres.append(np.asarray(est.centre[:2], dtype=float))
        size = np.array(est.size, dtype=float)
        size[1] = width
        return SimpleNamespace(estimate=ObjectEstimate(est.centre, size, est.yaw),
                               shift=shift)


@pytest.mark.parametrize(("readings", "joined"), [
    ([(0.040, 0.0), (0.040, 0.0), (0.040, 0.0)], True),
    # an object at an angle to the line: the centres drift linearly, still one object
    ([(0.041, -0.006), (0.041, 0.0), (0.041, 0.006)], True),
    # the line crosses one object twice and another once (tuning seed 113's kind)
    ([(0.052, 0.0), (0.052, 0.020), (0.0555, 0.0)], False),
    ([(0.040, 0.0), (0.040, 0.005), (0.040, 0.0)], False),
    # widths 5 mm apart: a dome on two corners
    ([(0.040, 0.0), (0.045, 0.0), (0.040, 0.0)], False),
])
def test_touch_join_needs_one_width_and_centres_on_one_line(readings, joined) -> None:
    a, b = _box(0.2, 0.5, 0.10, 0.03, 0.0), _box(0.34, 0.5, 0.06, 0.015, 0.0)
    robot = _Touches(readings)
    res = pieces.touch_join(robot, a, b)
    # touched at a's centre, in the gap's middle (ends at 0.25 and 0.31) and at b's centre
    assert [c[0] for c in robot.centres] == pytest.approx([0.2, 0.28, 0.34])
    assert (res is not None) is joined
    if joined:
        est, widths = res
        assert est.size[0] == pytest.approx(0.37 - 0.15)
        assert est.centre[0] == pytest.approx(0.26)
        assert est.centre[1] == pytest.approx(0.5 + np.mean([r[1] for r in readings]))
        assert widths == pytest.approx([r[0] for r in readings])
