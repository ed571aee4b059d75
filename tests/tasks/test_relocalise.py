"""Re-localisation by touch in the chain's sampler (tactgp/tasks/chain.py, robot_sampler
with ``relocalise``): an action that fails on a box too narrow for its object is followed
by a side touch and succeeds on the touched width; a box whose object is another box's is
dropped. Checked against the same press on the true pose."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from tactgp.errors import ActionFailedError, ApproachBlockedError, PieceError, RobotError
from tactgp.robot.ends import AroundTouch
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ObjectEstimate
from tactgp.tasks import acting
from tactgp.tasks.acting import robot_sampler

NAME = "foam_ribbed"   # 70 mm wide


def _robot() -> TactileRobot:
    return TactileRobot(Scene([PlacedObject(NAME, (0.32, 0.5), 0.4)]), seed=0)


def _narrow(true: ObjectEstimate) -> ObjectEstimate:
    n = np.array([-np.sin(true.yaw), np.cos(true.yaw), 0.0])
    return ObjectEstimate(centre=true.centre + 0.006 * n,
                          size=true.size - np.array([0.0, 0.040, 0.0]), yaw=true.yaw)


def test_a_failed_press_is_relocalised_and_repeated():
    alone = _robot()
    reference = robot_sampler(alone, [alone.true_estimate(NAME)])(0, "stiffness")
    robot = _robot()
    true = robot.true_estimate(NAME)
    estimates = [_narrow(true)]
    with pytest.raises(ActionFailedError, match="met something while descending"):
        robot_sampler(_robot(), estimates)(0, "stiffness")
    sample = robot_sampler(robot, estimates, relocalise=True)
    s = sample(0, "stiffness")
    assert s[0] == pytest.approx(reference[0], rel=0.02)
    assert robot.disturbances == []


def test_a_piece_of_another_box_is_dropped():
    robot = _robot()
    true = robot.true_estimate(NAME)
    u = np.array([np.cos(true.yaw), np.sin(true.yaw), 0.0])
    piece = ObjectEstimate(centre=true.centre + 0.06 * u,
                           size=np.array([0.07, 0.02, true.size[2]]), yaw=true.yaw)
    sample = robot_sampler(robot, [true, piece], relocalise=True)
    with pytest.raises(PieceError, match=r"object 0's .*object 1 is dropped") as info:
        sample(1, "stiffness")
    assert (info.value.index, info.value.of) == (1, 0)


def test_a_box_inside_another_that_cannot_be_touched_around_is_a_piece_of_it():
    """Tuning seed 128's kind: a sliver at one end of a box the touches all around made
    whole; its own actions and touches fail, and its centre lies in that box."""
    whole = ObjectEstimate(centre=np.array([0.3, 0.5, 0.035]),
                           size=np.array([0.12, 0.05, 0.07]), yaw=0.0)
    sliver = ObjectEstimate(centre=np.array([0.245, 0.5, 0.035]),
                            size=np.array([0.02, 0.004, 0.07]), yaw=np.pi / 2)

    def blocked(est, prop):
        raise RobotError("the fingers closed on nothing")

    with pytest.raises(PieceError, match=r"centre lies in object 0's box .* object 1 is "
                                         r"dropped") as info:
        acting.act_or_relocalise(_truncated(4), [whole, sliver], 1, "stiffness", blocked,
                                 around=True)
    assert (info.value.index, info.value.of) == (1, 0)
    # the same object alone is not a piece: the failure is an ordinary one
    with pytest.raises(ActionFailedError, match="touching all around it failed too") as info:
        acting.act_or_relocalise(_truncated(4), [sliver], 0, "stiffness", blocked,
                                 around=True)
    assert not isinstance(info.value, PieceError)


def test_a_press_next_to_a_neighbour_moves_along_the_length():
    # glass_block 21 mm beside the bar's +y face, its near end 10 mm past the bar's centre:
    # finger B, descending 25 mm from the centre, meets it; 40 mm further along it does not.
    bar = PlacedObject("wood_bar_weighted", (0.32, 0.5), 0.0)
    scene = Scene([bar, PlacedObject("glass_block", (0.39, 0.566), 0.0)])
    robot = TactileRobot(scene, seed=0)
    estimates = [robot.true_estimate("wood_bar_weighted"), robot.true_estimate("glass_block")]
    with pytest.raises(ActionFailedError, match="finger B met something"):
        robot_sampler(TactileRobot(scene, seed=0), estimates)(0, "stiffness")
    s = robot_sampler(robot, estimates, relocalise=True)(0, "stiffness")
    alone = TactileRobot(Scene([bar]), seed=0)
    reference = robot_sampler(alone, [alone.true_estimate("wood_bar_weighted")])(0, "stiffness")
    assert s[0] == pytest.approx(reference[0], rel=0.01)
    assert robot.disturbances == []


def test_a_neighbour_along_the_whole_face_is_cleared_by_a_closer_descent(monkeypatch):
    # rubber_bar_ribbed parallel to the bar, 26 mm from its +y face along its whole length:
    # descending 10 mm off the faces, finger B or C meets it (the dome's 20 mm plus 10 mm
    # need 30 mm) wherever along the length the grasp goes; 4 mm off (24 mm) it does not.
    bar = PlacedObject("wood_bar_weighted", (0.32, 0.5), 0.0)
    scene = Scene([bar, PlacedObject("rubber_bar_ribbed", (0.32, 0.566), 0.0)])
    estimates = lambda r: [r.true_estimate("wood_bar_weighted"),  # noqa: E731
                           r.true_estimate("rubber_bar_ribbed")]
    blocked = TactileRobot(scene, seed=0)
    with pytest.raises(ActionFailedError, match=r"finger [BC] met something"):
        robot_sampler(blocked, estimates(blocked))(0, "stiffness")
    with monkeypatch.context() as m:   # no closer descent: the other retries fail
        m.setattr(acting, "CLOSE_CLEARANCE", 0.010)
        blocked = TactileRobot(scene, seed=0)
        with pytest.raises(ActionFailedError, match=r"met something"):
            robot_sampler(blocked, estimates(blocked), relocalise=True)(0, "stiffness")
    robot = TactileRobot(scene, seed=0)
    sample = robot_sampler(robot, estimates(robot), relocalise=True)
    s, t = sample(0, "stiffness"), sample(0, "texture")
    alone = TactileRobot(Scene([bar]), seed=0)
    ref = robot_sampler(alone, [alone.true_estimate("wood_bar_weighted")])
    assert s[0] == pytest.approx(ref(0, "stiffness")[0], rel=0.01)
    assert t[:3] == pytest.approx(ref(0, "texture")[:3], rel=0.1)
    assert robot.disturbances == []


def _one_face_box(true: ObjectEstimate) -> ObjectEstimate:
    """A box like the demo's (tuning seed 112, second layout) for an object the
    exploration saw from one side only: 59 x 55 mm, its centre 25 mm off, 67 degrees
    turned."""
    u = np.array([np.cos(true.yaw), np.sin(true.yaw), 0.0])
    n = np.array([-u[1], u[0], 0.0])
    return ObjectEstimate(centre=true.centre + 0.02 * u - 0.015 * n,
                          size=np.array([0.059, 0.055, true.size[2]]),
                          yaw=float((true.yaw + np.radians(67.0)) % np.pi))


def _block_beside_a_bar() -> Scene:
    # glass_block (120 x 50 mm) at -41 degrees, a bar 45 mm off its corner
    return Scene([PlacedObject("glass_block", (0.34, 0.39), -0.72),
                  PlacedObject("wood_bar_grooved", (0.34, 0.53), 0.0)])


def test_touching_all_around_finds_the_box_a_side_touch_cannot():
    robot = TactileRobot(_block_beside_a_bar(), seed=0)
    true = robot.true_estimate("glass_block")
    estimates = [_one_face_box(true), robot.true_estimate("wood_bar_grooved")]
    with pytest.raises(RobotError):
        robot.touch_sides(estimates[0])
    est = acting.relocalise_around(robot, estimates, 0)
    assert np.linalg.norm(est.centre[:2] - true.centre[:2]) < 0.003
    assert abs((est.yaw - true.yaw + np.pi / 2) % np.pi - np.pi / 2) < np.radians(2.0)
    assert est.size[:2] == pytest.approx(true.size[:2], abs=0.004)
    assert robot.disturbances == []


def test_a_press_on_a_one_face_box_is_made_on_the_box_touched_all_around():
    robot = TactileRobot(_block_beside_a_bar(), seed=0)
    true = robot.true_estimate("glass_block")
    estimates = [_one_face_box(true), robot.true_estimate("wood_bar_grooved")]
    with pytest.raises(ActionFailedError, match="met something while descending"):
        robot_sampler(TactileRobot(_block_beside_a_bar(), seed=0), estimates,
                      relocalise=False)(0, "stiffness")
    s = robot_sampler(robot, estimates, relocalise=True)(0, "stiffness")
    alone = TactileRobot(Scene([PlacedObject("glass_block", (0.34, 0.39), -0.72)]), seed=0)
    reference = robot_sampler(alone, [alone.true_estimate("glass_block")])(0, "stiffness")
    assert s[0] == pytest.approx(reference[0], rel=0.01)


def _rectangle_touches(xs, faces, ends, ys, probes=()) -> AroundTouch:
    """12 touches on an axis-aligned rectangle: 4 on each long face (y = ``faces``, at
    ``xs``), then 2 on each end (x = ``ends``, at ``ys``), each with its probe's motion
    into the face."""
    pts = ([(x, faces[1]) for x in xs] + [(x, faces[0]) for x in xs]
           + [(ends[1], y) for y in ys] + [(ends[0], y) for y in ys])
    dirs = [(0, -1)] * 4 + [(0, 1)] * 4 + [(-1, 0)] * 2 + [(1, 0)] * 2
    return AroundTouch(np.array([(x, y, 0.03) for x, y in pts]), np.array(dirs, float),
                       [None] * len(pts), list(probes))


class _TouchStub:
    """A robot whose side touch finds nothing and whose touches all around lie on the
    true 120 x 50 mm box at (0.3, 0.5), yaw 0: 4 on each long face, 2 on each end."""

    def touch_sides(self, est):
        raise RobotError("side touch: no face within 35 mm")

    def touch_around(self, est, options=None, neighbours=()):
        return _rectangle_touches([0.26, 0.28, 0.32, 0.34], (0.475, 0.525), (0.24, 0.36),
                                  (0.49, 0.51))

    def touch_gap(self, box, axis):
        raise RobotError("touch gap: finger A fits nowhere inside the box")


def test_a_grasp_blocked_wherever_it_fits_is_tried_on_the_box_touched_all_around():
    """The 'neighbour' a finger met is a stray cluster beside a badly boxed object: moving
    along the length does not help, the box from touches all around does."""
    true_centre = np.array([0.3, 0.5])
    bad = ObjectEstimate(centre=np.array([0.3, 0.515, 0.035]),
                         size=np.array([0.12, 0.03, 0.07]), yaw=0.0)
    stray = ObjectEstimate(centre=np.array([0.3, 0.44, 0.035]),
                           size=np.array([0.08, 0.02, 0.07]), yaw=0.0)
    tried = []

    def act(est, prop):
        tried.append(est)
        if np.linalg.norm(np.asarray(est.centre[:2]) - true_centre) > 0.003:
            raise ApproachBlockedError("A", np.array([0.3, 0.47, 0.07]), 1.0)
        return np.array([1.0]), None

    estimates = [bad, stray]
    with pytest.raises(ActionFailedError, match="wherever the grasp fitted"):
        acting.act_or_relocalise(_TouchStub(), list(estimates), 0, "stiffness", act)
    x, _ = acting.act_or_relocalise(_TouchStub(), estimates, 0, "stiffness", act,
                                    around=True)
    assert x[0] == 1.0
    assert np.linalg.norm(estimates[0].centre[:2] - true_centre) < 1e-3
    assert estimates[0].size[:2] == pytest.approx([0.12, 0.05], abs=1e-3)
    assert estimates[0].yaw == pytest.approx(0.0, abs=1e-3) or (
        estimates[0].yaw == pytest.approx(np.pi, abs=1e-3))


def _truncated(n: int) -> _TouchStub:
    """A :class:`_TouchStub` whose touches all around are only the first ``n`` of its 12
    (4 on each long face first, then the ends')."""
    class _Truncated(_TouchStub):
        def touch_around(self, est, options=None, neighbours=()):
            t = super().touch_around(est)
            return AroundTouch(t.contacts[:n], t.directions[:n], t.objects[:n], [])
    return _Truncated()


def test_touches_all_around_on_too_few_faces_are_refused():
    est = ObjectEstimate(centre=np.array([0.3, 0.5, 0.035]),
                         size=np.array([0.12, 0.05, 0.07]), yaw=0.0)
    with pytest.raises(RobotError, match="on 2 faces, fewer than three"):
        acting.relocalise_around(_truncated(8), [est], 0)


def test_two_objects_touched_as_one_are_refused():
    """Touches all around two 120 x 50 mm blocks 30 mm apart (at y 0.46 and 0.54): the
    hull's faces fit one 120 x 130 mm box, but a probe along the gap went through it."""
    class _Two(_TouchStub):
        def touch_around(self, est, options=None, neighbours=()):
            gap = SimpleNamespace(start=np.array([0.45, 0.5, 0.03]),
                                  direction=np.array([-1.0, 0.0, 0.0]), depth=0.18)
            return _rectangle_touches([0.26, 0.28, 0.32, 0.34], (0.435, 0.565),
                                      (0.24, 0.36), (0.45, 0.55), [gap])
    est = ObjectEstimate(centre=np.array([0.3, 0.5, 0.035]),
                         size=np.array([0.12, 0.05, 0.07]), yaw=0.0)
    with pytest.raises(RobotError, match=r"no one object's box .* 1 probe path\(s\) cross"):
        acting.relocalise_around(_Two(), [est], 0)


def test_a_descent_stopped_beside_a_touched_box_is_tried_closer():
    """Report seed 0's kind: the finger is stopped by a neighbour whose own box lies too
    far off to be recognised as the obstacle; after the box is touched all around, the
    default descent is stopped again, and the closer one is tried on the touched box."""
    true_centre = np.array([0.3, 0.5])
    bad = ObjectEstimate(centre=np.array([0.3, 0.515, 0.035]),
                         size=np.array([0.12, 0.03, 0.07]), yaw=0.0)
    calls = []

    def act(est, prop):
        calls.append("default")
        raise ApproachBlockedError("B", np.array([0.3, 0.555, 0.07]), 1.0)

    def close_act(est, prop):
        calls.append("close")
        if np.linalg.norm(np.asarray(est.centre[:2]) - true_centre) > 0.003:
            raise ApproachBlockedError("B", np.array([0.3, 0.555, 0.07]), 1.0)
        return np.array([2.0]), None

    with pytest.raises(ActionFailedError, match="re-localised by touching all around it"):
        acting.act_or_relocalise(_TouchStub(), [bad], 0, "stiffness", act, around=True)
    calls.clear()
    close: set[int] = set()
    estimates = [bad]
    x, _ = acting.act_or_relocalise(_TouchStub(), estimates, 0, "stiffness", act,
                                    close_act=close_act, close=close, around=True)
    assert x[0] == 2.0 and close == {0}
    assert calls == ["default", "default", "close"]   # the first, the touched box twice
    assert np.linalg.norm(estimates[0].centre[:2] - true_centre) < 1e-3


def test_touches_all_around_reach_a_long_bars_ends_along_its_axis():
    """A 220 x 40 mm bar boxed 53 mm long: two of the bearings run along the estimated
    axis onto its end faces (with bearings from the world's +x instead, this bar at yaw
    0.3 came out 208 mm long and 3 mm off: no probe met either end face square on)."""
    robot = TactileRobot(Scene([PlacedObject("plastic_bar_fine", (0.32, 0.5), 0.3)]), seed=0)
    true = robot.true_estimate("plastic_bar_fine")
    short = ObjectEstimate(centre=true.centre + np.array([0.01, 0.0, 0.0]),
                           size=np.array([0.053, 0.04, true.size[2]]), yaw=true.yaw + 0.05)
    box = acting.relocalise_around(robot, [short], 0)
    assert box.size[:2] == pytest.approx([0.220, 0.040], abs=0.002)
    assert np.linalg.norm(box.centre[:2] - true.centre[:2]) < 0.002
    assert abs(box.yaw - true.yaw) < np.radians(1.0)


def test_touches_beside_a_sliver_box_are_kept_for_the_object():
    """Tuning seed 128's kind: the object's far end was localised as a 1.4 mm sliver. The
    touches on that end lie in the sliver's box, which is too thin to be an object, so they
    are the touched object's own and the fit spans the whole 120 x 50 mm box."""
    est = ObjectEstimate(centre=np.array([0.25, 0.5, 0.035]),
                         size=np.array([0.03, 0.007, 0.07]), yaw=np.pi / 2)
    sliver = ObjectEstimate(centre=np.array([0.36, 0.5, 0.035]),
                            size=np.array([0.05, 0.0014, 0.07]), yaw=np.pi / 2)
    box = acting.relocalise_around(_TouchStub(), [est, sliver], 0)
    assert box.size[:2] == pytest.approx([0.12, 0.05], abs=1e-3)
    assert box.centre[:2] == pytest.approx([0.30, 0.50], abs=1e-3)
    # a neighbour as wide as an object (30 mm: x 0.345 .. 0.375, 10 mm margin) keeps its
    # touches: those on that end and at x 0.34 are left out, and the box ends at the long
    # faces' last touches left (x 0.24 .. 0.32)
    wide = replace(sliver, size=np.array([0.05, 0.03, 0.07]))
    short = acting.relocalise_around(_TouchStub(), [est, wide], 0)
    assert short.size[0] == pytest.approx(0.08, abs=2e-3)


def test_touches_all_around_are_made_again_from_a_box_that_turned():
    """Report seed 9's kind: a 50 x 36 mm box at one end of a 230 mm bar, 14 degrees off.
    The first round's probes along that axis meet the long faces; made again from the box
    they gave (turned 14 degrees, grown), the second round reaches the far end."""
    robot = TactileRobot(Scene([PlacedObject("metal_bar", (0.424, 0.335), 3.04)]), seed=0)
    true = robot.true_estimate("metal_bar")
    u = np.array([np.cos(true.yaw), np.sin(true.yaw), 0.0])
    end = ObjectEstimate(centre=true.centre - 0.09 * u, size=np.array([0.05, 0.036,
                                                                       true.size[2]]),
                         yaw=true.yaw - np.radians(14.0))
    calls = []
    real = robot.touch_around

    def counted(est, *args, **kwargs):
        calls.append(est)
        return real(est, *args, **kwargs)

    robot.touch_around = counted
    box = acting.relocalise_around(robot, [end], 0)
    assert len(calls) == 2
    assert box.size[0] == pytest.approx(true.size[0], abs=0.003)
    assert np.linalg.norm(box.centre[:2] - true.centre[:2]) < 0.003
    # a box the first round hardly changed is not touched again
    calls.clear()
    again = acting.relocalise_around(robot, [box], 0)
    assert len(calls) == 1 and again.size[0] == pytest.approx(box.size[0], abs=0.002)


def test_a_crossing_object_is_adopted_and_a_piece_along_the_box_dropped():
    """A re-localised box whose centre lies in another object's box: turned 85 degrees
    from it, with an axis, it is an object crossing that (too long) box and is kept;
    along it, it is a piece of that object and is dropped."""
    long_box = ObjectEstimate(centre=np.array([0.40, 0.50, 0.03]),
                              size=np.array([0.33, 0.043, 0.06]), yaw=0.0)
    crossing = ObjectEstimate(centre=np.array([0.54, 0.50, 0.03]),
                              size=np.array([0.22, 0.04, 0.06]), yaw=np.radians(85.0))
    estimates = [long_box, crossing]
    acting._adopt(estimates, 1, crossing, "why")
    assert estimates[1] is crossing
    piece = replace(crossing, yaw=np.radians(10.0))
    with pytest.raises(ActionFailedError, match=r"why object 0's box .* object 1 is dropped"):
        acting._adopt(estimates, 1, piece, "why")
    square = replace(crossing, size=np.array([0.05, 0.045, 0.06]))   # no axis to compare
    with pytest.raises(ActionFailedError, match="object 1 is dropped"):
        acting._adopt(estimates, 1, square, "why")


def _side_by_side(a: str, b: str, gap: float, yaw: float) -> tuple[TactileRobot, np.ndarray]:
    """Objects ``a`` and ``b`` parallel, side by side, ``gap`` apart across their width."""
    from tactgp.robot.objects import load_catalogue
    cat = load_catalogue()
    n = np.array([-np.sin(yaw), np.cos(yaw)])
    c = np.array([0.32, 0.5])
    ca = c - n * (cat[a].size[1] / 2 + gap / 2)
    cb = c + n * (cat[b].size[1] / 2 + gap / 2)
    robot = TactileRobot(Scene([PlacedObject(a, tuple(ca), yaw),
                                PlacedObject(b, tuple(cb), yaw)]), seed=0)
    return robot, np.r_[n, 0.0]


@pytest.mark.parametrize("gap", [0.022, 0.030])
def test_two_objects_side_by_side_touched_as_one_are_split_at_the_gap(gap):
    """A 140 x 60 mm block and a 200 x 70 mm bar side by side: an estimate of the block
    pushed 25 mm towards the bar and 20 % short gives, touched all around, a box around
    both (refused: a probe crossed it); the finger found in the gap touches the two facing
    faces, and the block's side of the gap gives its box."""
    robot, n = _side_by_side("wood_block", "foam_ribbed", gap, 0.4)
    true = robot.true_estimate("wood_block")
    est = ObjectEstimate(centre=true.centre + 0.025 * n, size=true.size * [0.8, 1.0, 1.0],
                         yaw=true.yaw + 0.05)
    neighbour = robot.true_estimate("foam_ribbed")
    far = ObjectEstimate(centre=neighbour.centre + 0.03 * n,
                         size=neighbour.size * [0.6, 0.7, 1.0], yaw=neighbour.yaw - 0.08)
    box = acting.relocalise_around(robot, [est, far], 0)
    assert np.linalg.norm(box.centre[:2] - true.centre[:2]) < 0.005
    np.testing.assert_allclose(box.size[:2], true.size[:2], atol=0.004)
    assert acting.axis_angle(box.yaw, true.yaw) < np.radians(1.5)


def test_a_box_wider_than_a_grasp_is_not_kept():
    """Touches that fit one box 200 x 160 mm (two 200 x 50 mm bars 60 mm apart, no probe
    into the gap) cannot be grasped as one object; with no gap the finger fits in,
    refused."""
    class _Wide(_TouchStub):
        def touch_around(self, est, options=None, neighbours=()):
            return _rectangle_touches([0.23, 0.27, 0.33, 0.37], (0.42, 0.58), (0.20, 0.40),
                                      (0.43, 0.57))
    est = ObjectEstimate(centre=np.array([0.3, 0.5, 0.035]),
                         size=np.array([0.12, 0.05, 0.07]), yaw=0.0)
    with pytest.raises(RobotError, match=r"wider than a grasp closes on, 140 mm.*splitting "
                                         r"it in two failed: touch gap"):
        acting.relocalise_around(_Wide(), [est], 0)


def test_touches_all_around_start_between_the_object_and_its_neighbours():
    """A 150 x 50 mm block between two bars, 23 and 26 mm off its long faces: from starts
    beyond the neighbours 9 of the 12 probes touch them (3 left, fewer than 6); started
    between the neighbours' boxes and the block, where the finger fits, they touch the
    block, and its box is the true one."""
    yaw = 0.6
    u = np.array([np.cos(yaw), np.sin(yaw)])
    n = np.array([-u[1], u[0]])
    c = np.array([0.32, 0.5])
    robot = TactileRobot(Scene([
        PlacedObject("rubber_block", tuple(c), yaw),
        PlacedObject("metal_bar", tuple(c + n * (0.025 + 0.023 + 0.02) + u * 0.03), yaw),
        PlacedObject("plastic_box", tuple(c - n * (0.025 + 0.026 + 0.035) - u * 0.02), yaw),
    ]), seed=0)
    true = [robot.true_estimate(k) for k in ("rubber_block", "metal_bar", "plastic_box")]
    est = ObjectEstimate(centre=true[0].centre + np.r_[0.012 * n, 0.0],
                         size=true[0].size * [0.7, 0.8, 1.0], yaw=yaw + 0.06)
    neighbours = [replace(true[1], size=true[1].size + np.array([0.0, 0.01, 0.0])),
                  replace(true[2], size=true[2].size + np.array([0.01, 0.01, 0.0]))]
    box = acting.relocalise_around(robot, [est, *neighbours], 0)
    assert np.linalg.norm(box.centre[:2] - true[0].centre[:2]) < 0.003
    np.testing.assert_allclose(box.size[:2], true[0].size[:2], atol=0.003)
    assert acting.axis_angle(box.yaw, yaw) < np.radians(1.0)
