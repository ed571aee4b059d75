"""How the chain acts on a localised object, and what it does when an action fails.

:func:`robot_sampler` is the learning's ``sample(object, property)`` on the robot: a
press, a slide or a CoM search at the object's estimated pose, each re-centring by touch
first. :func:`act_or_relocalise` is what follows an action that fails: a closer descent
or a grasp moved clear of a neighbour a finger met, or a side touch that re-localises the
object and one more try (issue 13's active re-localisation). The chain
(:mod:`tactgp.tasks.chain`) acts through them on each of its objects, and E2
(:mod:`tactgp.experiments.e2_record`) on its one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from tactgp.acquisition.learning import DEFAULT_PROPERTY_NAMES
from tactgp.errors import (
    ActionFailedError,
    ApproachBlockedError,
    ConfigError,
    PhysicsDivergenceError,
    PieceError,
    RobotError,
)
from tactgp.perception.localisation.tactile import (
    DEFAULT_FIT_TOLERANCE,
    DEFAULT_FREE_MARGIN,
    DEFAULT_MIN_INLIER_FRACTION,
    FaceFit,
    fit_box_faces,
    free_space_violations,
)
from tactgp.robot.actions.options import LiftOptions, PressOptions, SlideOptions
from tactgp.robot.gripper import max_opening
from tactgp.robot.refine import RefineOptions
from tactgp.robot.robot import TactileRobot
from tactgp.robot.signals import ObjectEstimate, ProbeSignals
from tactgp.tasks.perceive import measure_com, measure_stiffness, measure_texture
from tactgp.tasks.pieces import MIN_ELONGATION, axis_angle

#: ``learn.texture_descriptor`` values.
DESCRIPTORS = ("paper", "extended")


def estimates_from_report(report: dict) -> list[ObjectEstimate]:
    """The localised objects of a localisation report as action targets."""
    return [ObjectEstimate.from_dict(o) for o in report["objects"]]


#: How far along the length a press or slide is moved, in turn, when a finger met a
#: neighbour on the way down (m): the fingers' pair B/C spans 50 mm along the length.
NEIGHBOUR_SHIFTS = (0.02, 0.04)
#: The least distance between a moved grasp's centre and the object's ends (m): B and C
#: sit 25 mm either side of it and are 18 mm wide, which leaves 11 mm to spare.
GRASP_END_MARGIN = 0.045
#: A finger stopped within this of another object's box (m) is taken to have met that
#: object: the 10 mm dome plus half the 18 mm finger, rounded up (set, not tuned).
NEIGHBOUR_REACH = 0.025
#: The descent's clearance (m) when a finger met a neighbour on the way down with the
#: default 10 mm (:attr:`GraspOptions.approach_clearance`). Beside the face a descending
#: finger takes its clearance plus the dome's 20 mm diameter, so at 10 mm it needs a 30 mm
#: gap and the scene's 20-30 mm gaps block it; at 4 mm it needs 24 mm. 4 mm exceeds the
#: centre error across the width of 95 % of the boxes the localisation got right (demo
#: tuning seeds 110-129: 90th percentile 2.0 mm, 95th 3.0 mm); a finger that lands on the
#: object's top instead stops there (a guarded descent) and the action fails as before.
CLOSE_CLEARANCE = 0.004

#: A touch all around an object (:func:`relocalise_around`) within this of another
#: object's box (m) is taken for that neighbour's: a box the localisation got right lies
#: within a few millimetres of its faces (set, not tuned).
AROUND_NEIGHBOUR_MARGIN = 0.010
#: A box narrower than this (m) is not taken for a neighbour by :func:`relocalise_around`:
#: the catalogue's narrowest object is 40 mm wide, and a box of half that is a face seen
#: edge-on, a fragment of some object, possibly of the one being touched (tuning seed
#: 128: a 180 x 70 mm box localised as two 1-7 mm slivers at its ends; the touches on the
#: far end were taken for the other sliver's and the fit came out 70 x 40 mm).
MIN_NEIGHBOUR_WIDTH = 0.020
#: The fewest touches on the object itself that :func:`relocalise_around` fits a box to:
#: two per face of the four, less two for faces a neighbour hides (set, not tuned).
MIN_AROUND_TOUCHES = 6

#: An action on one object: ``act(estimate, property)`` -> (features, the refined
#: estimate, a dict or an :class:`ObjectEstimate`, or None).
Act = Callable[[ObjectEstimate, str], tuple[np.ndarray, object]]


def _as_estimate(refined: ObjectEstimate | dict) -> ObjectEstimate:
    return ObjectEstimate.from_dict(refined) if isinstance(refined, dict) else refined


def _other_box(xy: np.ndarray, estimates: Sequence[ObjectEstimate | None], i: int,
               margin: float = 0.0) -> int | None:
    """The index of an estimate other than ``i`` (None entries skipped) whose box, grown
    by ``margin`` (m), holds the point ``xy``, if any."""
    p = np.asarray(xy, dtype=float)[:2]
    for j, box in enumerate(estimates):
        if j == i or box is None:
            continue
        u = np.array([math.cos(box.yaw), math.sin(box.yaw)])
        d = p - np.asarray(box.centre[:2], dtype=float)
        along, across = float(d @ u), float(d @ np.array([-u[1], u[0]]))
        if abs(along) <= box.size[0] / 2 + margin and abs(across) <= box.size[1] / 2 + margin:
            return j
    return None


def _act_shifted(act: Act, estimates: Sequence[ObjectEstimate], i: int, prop: str,
                 blocked: ApproachBlockedError, other: int) -> tuple[np.ndarray, object]:
    """The action again with the grasp moved along the length away from the
    neighbour ``other`` a finger met on the way down (press and slide only: a CoM
    search's lifts are where the search puts them)."""
    est = estimates[i]
    u = np.array([math.cos(est.yaw), math.sin(est.yaw), 0.0])
    away = -math.copysign(1.0, float(np.dot(
        np.asarray(estimates[other].centre) - np.asarray(est.centre), u)))
    room = float(est.size[0]) / 2 - GRASP_END_MARGIN
    last: RobotError = blocked
    for step in NEIGHBOUR_SHIFTS:
        if step > room:
            break
        offset = away * step
        moved = replace(est, centre=np.asarray(est.centre, dtype=float) + offset * u)
        try:
            x, refined = act(moved, prop)
        except ApproachBlockedError as exc:
            last = exc
            continue
        except RobotError as exc:
            raise ActionFailedError(f"{prop} on object {i}, grasped {step * 1e3:.0f} mm "
                                    f"along clear of object {other}: {exc}") from exc
        if refined is not None:
            r = _as_estimate(refined)
            v = np.array([math.cos(r.yaw), math.sin(r.yaw), 0.0])
            refined = replace(r, centre=np.asarray(r.centre, dtype=float) - offset * v)
        return x, refined
    raise ActionFailedError(f"{prop} on object {i}: a finger met object {other} on the "
                            f"way down wherever the grasp fitted on the object: {last}")


def act_or_relocalise(robot: TactileRobot, estimates: list[ObjectEstimate], i: int,
                      prop: str, act: Act, relocalise: bool = True,
                      close_act: Act | None = None, close: set[int] | None = None,
                      around: bool = False) -> tuple[np.ndarray, object]:
    """``act(estimates[i], prop)``, and what the chain does when it fails on the robot.

    ``act(estimate, property)`` returns (features, the refined estimate or None);
    ``close_act`` is the same action descending :data:`CLOSE_CLEARANCE` off the faces.
    With ``relocalise`` (see :func:`robot_sampler`): a descent a finger stopped next to
    another object's box is retried with ``close_act`` (when given) and then with the
    grasp moved along the length (press and slide); otherwise a side touch re-localises
    the object (``estimates[i]`` is replaced by the touched estimate) and the action is
    tried once more, unless the touched faces lie in another object's box (a piece:
    dropped). An object the close descent served is added to ``close``, and its later
    actions descend close at once. With ``around``, a side touch that fails, or an action
    that fails again on the touched box, is followed by touches all around the object
    (:func:`relocalise_around`) and one last try on that box. On a touched box (side or
    all around) a descent stopped on the way down is tried once more with ``close_act``
    (:func:`_act_touched`). E2 acts on one object this way
    (:mod:`tactgp.experiments.e2_record`), the chain on each of its objects.

    Raises:
        ActionFailedError: the action (and its retries) failed on the robot.
    """
    if close_act is not None and close is not None and i in close:
        act = close_act
    try:
        return act(estimates[i], prop)
    except PhysicsDivergenceError as exc:
        raise ActionFailedError(f"{prop} on object {i}: {exc}") from exc
    except RobotError as exc:
        if not relocalise:
            raise ActionFailedError(f"{prop} on object {i}: {exc}") from exc
        first = exc
    if (isinstance(first, ApproachBlockedError)
            and _other_box(estimates[i].centre, estimates, i) is None):
        other = _other_box(first.point, estimates, i, NEIGHBOUR_REACH)
        if other is not None and close_act is not None and act is not close_act:
            try:
                out = close_act(estimates[i], prop)
            except ApproachBlockedError as exc:
                first, act = exc, close_act
            except RobotError as exc:   # a divergence included
                raise ActionFailedError(f"{prop} on object {i}, descending "
                                        f"{CLOSE_CLEARANCE * 1e3:.0f} mm off the faces clear "
                                        f"of object {other}: {exc}") from exc
            else:
                if close is not None:
                    close.add(i)
                return out
        if other is not None and prop != "com":
            try:
                out = _act_shifted(act, estimates, i, prop, first, other)
            except ActionFailedError as exc:
                if not around:
                    raise
                # the neighbour the finger met may be a piece of this object's own
                return _act_around(robot, estimates, i, prop, act,
                                   str(exc).removeprefix(f"{prop} on object {i}: "),
                                   close_act, close)
            if act is close_act and close is not None:
                close.add(i)
            return out
    touched = False   # whether the side touch gave a box (then the retry on it failed)
    try:
        est = robot.touch_sides(estimates[i]).estimate
        _adopt(estimates, i, est, f"{prop} on object {i}: {first}; the faces touched "
                                  "there lie in")
        touched = True
        return _act_touched(act, close_act, close, i, est, prop)
    except ActionFailedError:
        raise
    except RobotError as exc:
        if not around:
            raise ActionFailedError(
                f"{prop} on object {i}, re-localised by touch: {exc}" if touched else
                f"{prop} on object {i}: {first}; re-localising it by touch failed too: {exc}"
            ) from exc
        stage = "re-localised by a side touch" if touched else "the side touch failed"
        return _act_around(robot, estimates, i, prop, act, f"{first}; {stage}: {exc}",
                           close_act, close)


#: The touches all around are made once more from the box they gave when it turned by
#: more than this from the estimate they started from (rad) or grew by more than
#: :data:`AROUND_REPEAT_GROWTH`: probes along a badly turned axis meet the long faces,
#: not the ends (report seed 9 of 2026-12-24: a 50 x 36 mm box 14 degrees off a 230 mm
#: bar came out 143 mm long; from that box, the second round reaches the far end).
AROUND_REPEAT_TURN = math.radians(5.0)
#: ... or grew in length by more than this (m).
AROUND_REPEAT_GROWTH = 0.02


def relocalise_around(robot: TactileRobot, estimates: Sequence[ObjectEstimate], i: int
                      ) -> ObjectEstimate:
    """Object ``i``'s box from touches all around it (:func:`_around_once`), made once more
    from that box where it turned or grew much (:data:`AROUND_REPEAT_TURN`,
    :data:`AROUND_REPEAT_GROWTH`) or came from splitting a box of two objects (its
    touches were centred on the two, so its own far faces may be untouched); the second
    round's box where it passes the test, else the first's.

    Raises:
        RobotError: as :func:`_around_once`, in the first round.
    """
    est = estimates[i]
    box, split = _around_once(robot, estimates, i, est)
    turn = axis_angle(float(box.yaw), float(est.yaw))
    if (not split and turn <= AROUND_REPEAT_TURN
            and box.size[0] - est.size[0] <= AROUND_REPEAT_GROWTH):
        return box
    try:
        return _around_once(robot, estimates, i, box)[0]
    except PhysicsDivergenceError:
        raise
    except RobotError:
        return box


def _around_once(robot: TactileRobot, estimates: Sequence[ObjectEstimate], i: int,
                 est: ObjectEstimate) -> tuple[ObjectEstimate, bool]:
    """Object ``i``'s box from one round of touches all around ``est``, and whether it
    came from a split
    (:meth:`TactileRobot.touch_around`, its probes started between a neighbour and the
    object where the finger fits there):
    the touches that lie within :data:`AROUND_NEIGHBOUR_MARGIN` of another object's box
    (one at least :data:`MIN_NEIGHBOUR_WIDTH` wide) are that neighbour's and left out;
    the rest give the box by the localisation's own face fit
    (:func:`tactgp.perception.localisation.tactile.fit_box_faces`, each touch with its
    probe's direction); height and base are kept. The box must pass the
    localisation's own test of one object: at least 80 % of the touches on its faces and
    no probe's free path through it (two objects touched as one fail it: a probe goes
    into the gap between them), and be graspable (:data:`MAX_GRASP_WIDTH`). A box that
    fails, or one inside which the finger finds a gap, is split at that gap
    (:func:`_split_around`); a box that passes and cannot be split is kept.

    Raises:
        RobotError: fewer than :data:`MIN_AROUND_TOUCHES` touches on the object, fewer
            than three of its faces touched, or a box that fails the test and cannot be
            split.
    """
    # the neighbours: other boxes wide enough to be objects (fragments are left out)
    others = [e if j == i or e.size[1] >= MIN_NEIGHBOUR_WIDTH else None
              for j, e in enumerate(estimates)]
    t = robot.touch_around(est, neighbours=[e for j, e in enumerate(others)
                                            if j != i and e is not None])
    keep = [k for k, p in enumerate(t.contacts)
            if _other_box(p, others, i, AROUND_NEIGHBOUR_MARGIN) is None]
    if len(keep) < MIN_AROUND_TOUCHES:
        raise RobotError(f"touch around object {i}: {len(keep)} of {len(t.contacts)} "
                         f"touches off the neighbours' boxes, fewer than "
                         f"{MIN_AROUND_TOUCHES}")
    pts = t.contacts[keep]
    fit = fit_box_faces(pts, t.directions[keep])
    if fit.faces_seen < 3:
        raise RobotError(f"touch around object {i}: the touches lie on {fit.faces_seen} "
                         "faces, fewer than three")
    # the localisation's own test of one object (tactile.merge_fragments): the touches on
    # its faces, and no probe's free path through it
    inliers = float(np.mean(fit.residuals <= DEFAULT_FIT_TOLERANCE))
    free = _free_paths(t.probes)
    crossed = free_space_violations(fit, free, float(pts[:, 2].max()), DEFAULT_FREE_MARGIN)
    if inliers >= DEFAULT_MIN_INLIER_FRACTION and not crossed and (
            fit.width <= MAX_GRASP_WIDTH):
        # a box that passes may still hold two objects, a gap the test missed between them
        try:
            return _split_around(robot, i, est, _box(est, fit), pts, t.directions[keep],
                                 free, ""), True
        except PhysicsDivergenceError:
            raise
        except RobotError:
            return _box(est, fit), False
    why = (f"no one object's box explains the touches (the {fit.length * 1e3:.0f} x "
           f"{fit.width * 1e3:.0f} mm fit holds {inliers:.0%} of them on its faces, "
           f"{crossed} probe path(s) cross it"
           + (f", and it is wider than a grasp closes on, {MAX_GRASP_WIDTH * 1e3:.0f} mm)"
              if fit.width > MAX_GRASP_WIDTH else ")"))
    return _split_around(robot, i, est, _box(est, fit), pts, t.directions[keep], free,
                         why), True


#: The widest box a grasp closes on (m): the gripper's opening less the actions' approach
#: clearance on both sides (140 mm; the catalogue's widest object is 80 mm). A box of
#: touches all around that is wider holds more than one object.
MAX_GRASP_WIDTH = max_opening() - 2 * PressOptions().approach_clearance


def _free_paths(probes: Sequence[ProbeSignals]) -> np.ndarray:
    """`m x 2 x 3` each probe's free path: from its start to its contact, or to its end."""
    return np.array([(p.start, p.start + p.depth * np.asarray(p.direction))
                     for p in probes]).reshape(-1, 2, 3)


def _box(est: ObjectEstimate, fit: FaceFit) -> ObjectEstimate:
    """``est`` with the fitted rectangle's centre, length, width and yaw."""
    centre = np.asarray(est.centre, dtype=float).copy()
    centre[:2] = fit.centre
    size = np.asarray(est.size, dtype=float).copy()
    size[:2] = (fit.length, fit.width)
    return ObjectEstimate(centre=centre, size=size, yaw=float(fit.yaw))


def _split_around(robot: TactileRobot, i: int, est: ObjectEstimate, box: ObjectEstimate,
                  pts: np.ndarray, dirs: np.ndarray, free: np.ndarray, why: str
                  ) -> ObjectEstimate:
    """Object ``i``'s box when the touches all around ``est`` gave ``box``, a box that
    holds more than one object (``why``; empty when ``box`` passed the test and the
    split is tried because a gap may lie inside it): two objects side by side or end to
    end, touched as one.

    A gap through the box, along its length and then along its width, is looked for
    and the faces across it touched (:meth:`TactileRobot.touch_gap`). The touches all
    around (``pts``, their probes' motions ``dirs``) are split by the gap's centre line,
    and each side's box is fitted to its touches and the gap's touch on it, as in
    :func:`_around_once`. Object ``i``'s is the side where ``est``'s centre lies;
    its box must pass the same test (:data:`MIN_AROUND_TOUCHES`, three faces, the
    touches on its faces, no free path through it: ``free`` and the gap's probes) and
    be graspable.

    Raises:
        RobotError: no gap found, or object ``i``'s side gives no such box; naming why.
    """
    target = np.asarray(est.centre, dtype=float)[:2]
    centre = np.asarray(box.centre, dtype=float)[:2]
    tried = []
    for axis in (0, 1):
        try:
            g = robot.touch_gap(box, axis)
        except PhysicsDivergenceError:
            raise
        except RobotError as exc:
            tried.append(str(exc))
            continue
        way = np.sign(g.directions @ g.across)   # the side of the face each touch met
        if not (np.any(way < 0) and np.any(way > 0)):
            tried.append(f"the gap along the box's {('length', 'width')[axis]} was "
                         "touched on one side only")
            continue
        # the gap's centre line, midway between the faces touched across it
        off = (g.contacts[:, :2] - centre) @ g.across
        mid = 0.5 * (off[way < 0].mean() + off[way > 0].mean())
        side = np.sign((target - centre) @ g.across - mid) or 1.0
        mine = np.sign((pts[:, :2] - centre) @ g.across - mid) == side
        xy = np.vstack([pts[mine, :2], g.contacts[way == side, :2]])
        d = np.vstack([dirs[mine], g.directions[way == side]])
        label = f"the side of the gap along the box's {('length', 'width')[axis]}"
        if len(xy) < MIN_AROUND_TOUCHES:
            tried.append(f"{label}: {len(xy)} touches, fewer than {MIN_AROUND_TOUCHES}")
            continue
        fit = fit_box_faces(xy, d)
        inliers = float(np.mean(fit.residuals <= DEFAULT_FIT_TOLERANCE))
        paths = np.concatenate([free, _free_paths(g.probes)])
        top = float(max(pts[mine, 2].max(initial=0.0), g.contacts[:, 2].max()))
        crossed = free_space_violations(fit, paths, top, DEFAULT_FREE_MARGIN)
        if (fit.faces_seen < 3 or inliers < DEFAULT_MIN_INLIER_FRACTION or crossed
                or fit.width > MAX_GRASP_WIDTH):
            tried.append(f"{label}: a {fit.length * 1e3:.0f} x {fit.width * 1e3:.0f} mm "
                         f"fit on {fit.faces_seen} faces holds {inliers:.0%} of its "
                         f"touches, {crossed} probe path(s) cross it")
            continue
        return _box(box, fit)
    raise RobotError(f"touch around object {i}: {why}; splitting it in two failed: "
                     + "; ".join(tried))


def _act_touched(act: Act, close_act: Act | None, close: set[int] | None, i: int,
                 est: ObjectEstimate, prop: str) -> tuple[np.ndarray, object]:
    """``act`` on a box whose faces were just touched; a descent stopped on the way down
    is then tried once more with ``close_act`` (when given, and not ``act`` already).

    Why: the touched faces are where the object is, so what stops a finger beside them is
    something in the gap (a neighbour whose own box may be too far off to be recognised
    as the finger's obstacle); descending closer to the touched faces is the way down
    there."""
    try:
        return act(est, prop)
    except ApproachBlockedError:
        if close_act is None or act is close_act:
            raise
    out = close_act(est, prop)
    if close is not None:
        close.add(i)
    return out


def _act_around(robot: TactileRobot, estimates: list[ObjectEstimate], i: int, prop: str,
                act: Act, why: str, close_act: Act | None = None,
                close: set[int] | None = None) -> tuple[np.ndarray, object]:
    """The last resort of :func:`act_or_relocalise`: re-localise object ``i`` by touching
    all around it and act once more on that box (:func:`_act_touched`)."""
    try:
        est = relocalise_around(robot, estimates, i)
    except RobotError as exc:
        other = (None if isinstance(exc, PhysicsDivergenceError)
                 else _other_box(estimates[i].centre, estimates, i))
        if other is not None:
            # its touches met the object whose box it lies in: it is a piece of that one
            # (tuning seed 128 of 2026-12-24: a sliver at one end of a box whose other
            # sliver the touches all around had made the whole box)
            raise PieceError(f"{prop} on object {i}: {why}; touching all around it failed "
                             f"too ({exc}), and its centre lies in object {other}'s box "
                             f"(one object localised as two): object {i} is dropped",
                             index=i, of=other) from exc
        raise ActionFailedError(f"{prop} on object {i}: {why}; touching all around it "
                                f"failed too: {exc}") from exc
    _adopt(estimates, i, est, f"{prop} on object {i}: {why}; touched all around, its "
                              "centre lies in")
    try:
        return _act_touched(act, close_act, close, i, est, prop)
    except RobotError as exc:
        raise ActionFailedError(f"{prop} on object {i}, re-localised by touching all "
                                f"around it ({est.size[0] * 1e3:.0f} x "
                                f"{est.size[1] * 1e3:.0f} mm): {exc}") from exc


#: A re-localised box whose centre lies in another object's box is a piece of that one
#: unless it is turned from it by more than this (the localisation criterion's yaw
#: tolerance) and has an axis (length over width at least
#: :data:`tactgp.tasks.pieces.MIN_ELONGATION`, as the join of pieces asks): a piece of a
#: straight box runs along it, a crossing object does not (report seed 5 of 2026-12-24: a
#: 220 mm bar crossing the end of a neighbour's box that had taken in its contacts).
PIECE_MAX_TURN = math.radians(15.0)


def _adopt(estimates: list[ObjectEstimate], i: int, est: ObjectEstimate, why: str) -> None:
    """Make the re-localised ``est`` object ``i``'s estimate, unless its centre lies in
    another object's box and it runs along that box (:data:`PIECE_MAX_TURN`): then it is a
    piece of that one, and dropped."""
    other = _other_box(est.centre, estimates, i)
    if other is not None:
        turn = axis_angle(float(est.yaw), float(estimates[other].yaw))
        if turn > PIECE_MAX_TURN and est.size[0] >= MIN_ELONGATION * est.size[1]:
            estimates[i] = est
            return
        raise PieceError(f"{why} object {other}'s box (one object localised as two): "
                         f"object {i} is dropped", index=i, of=other)
    estimates[i] = est


def robot_sampler(
    robot: TactileRobot,
    estimates: Sequence[ObjectEstimate],
    *,
    texture_descriptor: str = "extended",
    com_gamma: float = 0.9,
    refine: RefineOptions | bool = True,
    touch_ends: bool = False,
    relocalise: bool = False,
    on_sample: Callable[[int, str, np.ndarray, float], None] | None = None,
) -> Callable[[int, str], np.ndarray]:
    """``sample(object index, property)`` executing the property's action on the robot.

    Properties: stiffness (one press, S), texture (one slide, the chosen descriptor), com
    (one CoM search, eta; with ``touch_ends`` over the length measured by touching both
    end faces, :func:`tactgp.robot.ends.touch_ends`); each first re-centres the gripper on
    the object by touch
    (``refine``: options of :func:`tactgp.robot.refine.refine_estimate`), and the refined
    pose becomes the object's estimate for its next action (objects move a little when
    lifted and put down; starting each touch from the last refined pose keeps the
    correction small). ``on_sample(i, property, features, seconds)`` is called after each.

    ``relocalise``: an action that fails on the robot (a finger met the object on the way
    down, the refinement found no faces where they were estimated, the fingers closed on
    nothing) is followed by a side touch (:func:`tactgp.robot.ends.touch_sides`: finger
    A touches both long faces from outside) and tried once more on the touched width and
    centre. If the faces touched lie inside another object's estimate, the object is
    taken for a piece of that one (one object localised as two clusters) and dropped.
    An action whose descent a finger stopped next to another localised object (within
    :data:`NEIGHBOUR_REACH` of its box: the finger met the neighbour) is tried again
    descending :data:`CLOSE_CLEARANCE` off the faces (and the object's later actions
    descend so at once); a press or slide still stopped so is tried with the grasp moved
    along the length away from the neighbour, by each of :data:`NEIGHBOUR_SHIFTS` that
    leaves the fingers on the object.

    Raises:
        ActionFailedError: the action failed on the robot (the loops then stop sampling
            that object or end learning early, instead of aborting).
    """
    estimates = list(estimates)
    if texture_descriptor not in DESCRIPTORS:
        raise ConfigError(f"texture_descriptor must be one of {DESCRIPTORS}, "
                          f"got {texture_descriptor!r}")

    close: set[int] = set()   # objects whose actions descend CLOSE_CLEARANCE off the faces

    def act_at(est: ObjectEstimate, prop: str, clearance: float | None
               ) -> tuple[np.ndarray, object]:
        """The action, descending ``clearance`` off the faces (None: the defaults)."""
        kw = {} if clearance is None else {"approach_clearance": clearance}
        ref = refine
        if clearance is not None and refine is not False:
            ref = replace(refine if isinstance(refine, RefineOptions) else RefineOptions(),
                          approach_clearance=clearance)
        if prop == "stiffness":
            m = measure_stiffness(robot, est, PressOptions(**kw) if kw else None,
                                  refine=ref)
            return np.array([m.stiffness]), m.signals.events.get("refined_estimate")
        if prop == "texture":
            t = measure_texture(robot, est, descriptor=texture_descriptor,
                                options=SlideOptions(**kw) if kw else None, refine=ref)
            x = t.paper if texture_descriptor == "paper" else t.extended
            return x, t.signals.events.get("refined_estimate")
        c = measure_com(robot, est, gamma=com_gamma,
                        options=LiftOptions(**kw) if kw else None, refine=ref,
                        touch_ends=touch_ends)
        return np.array([c.eta]), c.frame

    def act(est: ObjectEstimate, prop: str) -> tuple[np.ndarray, object]:
        return act_at(est, prop, None)

    def close_act(est: ObjectEstimate, prop: str) -> tuple[np.ndarray, object]:
        return act_at(est, prop, CLOSE_CLEARANCE)

    def sample(i: int, prop: str) -> np.ndarray:
        start = time.perf_counter()
        if prop not in DEFAULT_PROPERTY_NAMES:
            raise ConfigError(f"unknown property {prop!r}; properties are "
                              f"{DEFAULT_PROPERTY_NAMES}")
        x, refined = act_or_relocalise(robot, estimates, i, prop, act, relocalise,
                                       close_act=close_act, close=close, around=relocalise)
        if refined is not None:
            estimates[i] = _as_estimate(refined)
        x = np.asarray(x, dtype=np.float64)
        if on_sample is not None:
            on_sample(i, prop, x, time.perf_counter() - start)
        return x

    return sample


__all__ = ["AROUND_NEIGHBOUR_MARGIN", "CLOSE_CLEARANCE", "DESCRIPTORS", "GRASP_END_MARGIN",
           "MAX_GRASP_WIDTH", "MIN_AROUND_TOUCHES", "MIN_NEIGHBOUR_WIDTH", "NEIGHBOUR_REACH",
           "NEIGHBOUR_SHIFTS",
           "Act", "act_or_relocalise", "estimates_from_report", "relocalise_around",
           "robot_sampler"]
