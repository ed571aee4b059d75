"""Property perception on the UR10 robot: the CoM search finds the true centre of mass,
and the stiffness feature orders the catalogue objects by their stiffness, repeatably.

Real robot actions, no mocks. The default run checks one object per property group
(about a minute on two loaded cores); ``-m slow`` runs the catalogue-wide checks.
"""

from __future__ import annotations

import numpy as np
import pytest

from tactgp.errors import InvalidInputError
from tactgp.perception.com import com_search
from tactgp.robot.objects import load_catalogue
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene
from tactgp.robot.signals import ObjectEstimate
from tactgp.tasks.perceive import (
    LIFT_MARGIN,
    measure_com,
    measure_stiffness,
    measure_texture,
)

#: Where the objects are placed: near the middle of the table, length along +Y.
PLACE = (0.32, 0.50)
YAW = np.pi / 2
#: The localisation error of the stiffness repeatability tests: Gaussian, truncated at
#: twice the std; 2 mm along the length, 1.5 mm across the width, 1.5 degrees of yaw (up
#: to 4 mm, 3 mm, 3 degrees). measure_stiffness re-centres by touch before pressing
#: (tactgp.robot.refine); without it 1 degree of yaw made soft pads read 10-50 x.
ALONG_ERROR = 0.002
ACROSS_ERROR = 0.0015
YAW_ERROR = np.radians(1.5)
#: One object per stiffness group: foam, rubber, plastic, wood, hard.
GROUP_OBJECTS = ("foam_block", "rubber_block", "plastic_box", "wood_block", "glass_block")
#: CoM offsets across the catalogue's range: 0, +30, -30 mm in the default run ...
COM_OBJECTS = ("foam_block", "sponge_bar", "plastic_case")
#: ... and -15, +15, +20, -25, +35, -30 (a heavy low-friction bar), +40 mm under slow.
COM_OBJECTS_SLOW = ("rubber_mat", "wood_block_ribbed", "glass_ribbed",
                    pytest.param("foam_brick_weighted", marks=pytest.mark.xfail(
                        strict=True, reason=(
                            "known failure: in the first lift's failed tries (grip 0.5, 1.0 N) "
                            "the brick hangs 3.5-16 degrees tilted and is put down shifted "
                            "+3.4 mm along its length, so the search ends 6.5 mm from the "
                            "CoM in the frame it started in (E2: median 4.6 mm, max 8.1 mm; "
                            "docs/results/e2/report.md). Fix: detect the tilt during the "
                            "lift and abort before putting it down."))),
                    "rubber_grip_bar", "metal_bar", "wood_bar_weighted")
CATALOGUE = load_catalogue()


def _robot(name: str, seed: int, position=PLACE, yaw=YAW) -> TactileRobot:
    return TactileRobot(Scene([PlacedObject(name, position, yaw)]), seed=seed)


def _jittered(robot: TactileRobot, name: str, rng: np.random.Generator) -> ObjectEstimate:
    true = robot.true_estimate(name)
    along, across, dyaw = (float(np.clip(rng.normal(0, std), -2 * std, 2 * std))
                           for std in (ALONG_ERROR, ACROSS_ERROR, YAW_ERROR))
    c, s = np.cos(true.yaw), np.sin(true.yaw)
    centre = np.asarray(true.centre, dtype=float).copy()
    centre[:2] += along * np.array([c, s]) + across * np.array([-s, c])
    return ObjectEstimate(centre=centre, size=true.size.copy(), yaw=float(true.yaw + dyaw))


def _check_com(name: str, seed: int) -> None:
    spec = CATALOGUE[name]
    robot = _robot(name, seed)
    result = measure_com(robot, robot.true_estimate(name), gamma=1.0)
    assert abs(result.estimate - spec.com_offset) < 0.005, (name, result.positions)
    assert abs(result.eta - spec.eta) < 0.05
    assert result.stopped_by == "step"
    assert len(result.signals) == len(result.positions) == len(result.grip_forces)
    # the grip that held one lift is where the next starts: it never decreases
    assert np.all(np.diff(result.grip_forces) >= 0)


@pytest.mark.parametrize("name", COM_OBJECTS)
def test_com_search_finds_the_centre_of_mass(name: str) -> None:
    """Found within 5 mm, eta within 0.05 of ObjectSpec.eta, by the step rule."""
    _check_com(name, seed=0)


@pytest.mark.slow
@pytest.mark.parametrize("name", COM_OBJECTS_SLOW)
def test_com_search_across_the_catalogue_offsets(name: str) -> None:
    _check_com(name, seed=1)


def test_com_search_margin_matches_the_lift() -> None:
    """The search never asks the lift for a position it refuses (B and C on the object)."""
    asked: list[float] = []

    def lift(position: float):
        asked.append(position)
        raise InvalidInputError("stop")

    with pytest.raises(InvalidInputError):
        com_search(lift, 0.12, LIFT_MARGIN)
    assert asked == [0.0]
    robot = _robot("glass_block", 0)
    short = ObjectEstimate(centre=np.zeros(3), size=np.array([0.07, 0.05, 0.07]), yaw=0.0)
    with pytest.raises(InvalidInputError, match="no lifting positions"):
        measure_com(robot, short)
    with pytest.raises(InvalidInputError, match="rule"):
        measure_com(robot, robot.true_estimate("glass_block"), rule="nearest")


def _stiffness_runs(names, repeats: int, localisation_error: bool) -> dict[str, np.ndarray]:
    """S of ``repeats`` presses per object, each with its own placement (centre within
    +-20 mm, yaw within +-10 degrees) and noise seed, and, if asked, the estimate error
    ALONG/ACROSS/YAW_ERROR; every press re-centres by touch first."""
    out = {}
    for k, name in enumerate(names):
        values = []
        for rep in range(repeats):
            rng = np.random.default_rng([k, rep])
            position = tuple(np.asarray(PLACE) + rng.uniform(-0.02, 0.02, 2))
            robot = _robot(name, 100 * k + rep, position, YAW + rng.uniform(-0.17, 0.17))
            estimate = (_jittered(robot, name, rng) if localisation_error
                        else robot.true_estimate(name))
            values.append(measure_stiffness(robot, estimate).stiffness)
        out[name] = np.array(values)
    return out


def _check_stiffness(runs: dict[str, np.ndarray]) -> None:
    for name, s in runs.items():
        cv = s.std() / s.mean()
        assert cv < 0.05, (name, s)
    means = {n: s.mean() for n, s in runs.items()}
    by_stiffness = sorted(means, key=lambda n: CATALOGUE[n].stiffness)
    assert np.all(np.diff([means[n] for n in by_stiffness]) > 0), means


def test_stiffness_orders_one_object_per_group() -> None:
    """Foam < rubber < plastic < wood < glass, CV < 5 % over 3 noisy presses at
    different placements (the estimate exact)."""
    _check_stiffness(_stiffness_runs(GROUP_OBJECTS, 3, localisation_error=False))


def test_stiffness_is_repeatable_under_the_localisation_error() -> None:
    """The same with the estimate 2 mm along, 1.5 mm across, 1.5 degrees off (std; up to
    4 mm, 3 mm, 3 degrees). Before the touch refinement and the press's 0.5 ms timestep,
    E2 had 26 of 400 presses off their median by > 20 % at a third of these errors."""
    _check_stiffness(_stiffness_runs(GROUP_OBJECTS, 3, localisation_error=True))


@pytest.mark.slow
def test_stiffness_orders_the_catalogue() -> None:
    """All 20 objects, 4 presses each under the localisation error (own placement and
    noise): CV < 5 % each and the means strictly ordered by pad stiffness, within the
    groups too, where pads differ by 2.5-5 %. Two things in the press make that hold: the
    stiff pad contact from light contact on (with the surfaces' soft one a ridged or
    knurled pad read 3.5-6.5 % high on pads >= 3900 N/m) and the wrist's turn that
    balances B and C on their one pad plate (without it rubber_grip_bar once read 1.62
    instead of 1.31, C having dropped out)."""
    _check_stiffness(_stiffness_runs(list(CATALOGUE), 4, localisation_error=True))


def test_texture_measurement_returns_both_descriptors() -> None:
    robot = _robot("wood_bar_grooved", 0)
    t = measure_texture(robot, robot.true_estimate("wood_bar_grooved"))
    assert t.paper.shape == (15,) and t.extended.shape == (21,)
    np.testing.assert_array_equal(t.extended[:15], t.paper)
    # 8 mm grooves: the dominant spatial frequency of A's along-slide force is 1 / 8 mm
    assert abs(t.extended[18] - 125.0) < 34.0
    with pytest.raises(InvalidInputError, match="descriptor"):
        measure_texture(robot, robot.true_estimate("wood_bar_grooved"), descriptor="fft")
