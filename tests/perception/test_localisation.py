"""Tests of tactgp.perception.localisation (docs/method.md section 1, "Localisation and mapping").

Synthetic tactile point clouds are made the way the geometric probe makes them: for each
of the four directions X+, Y-, X-, Y+ the fingertip's leading point starts at every
start-plane grid point (cell centres 40 mm apart in X/Y, levels 15-60 mm in Z) and moves
until its 10 mm dome first touches a box, which hides faces behind other boxes as the real
finger would; the contact is the leading point, with 1 mm noise in XY.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sklearn.cluster import MeanShift
from sklearn.metrics import adjusted_rand_score

from tactgp.errors import InvalidInputError
from tactgp.perception import localisation as loc
from tactgp.perception.localisation import paper as loc_paper
from tactgp.perception.localisation import tactile as loc_tactile
from tactgp.robot.objects import load_catalogue
from tactgp.robot.signals import ObjectEstimate

# Workspace of docs/method.md section 1 (m): 640 x 1000 mm, grid cell centres, Z levels.
WS_X, WS_Y = 0.64, 1.0
GRID_X = 0.02 + 0.04 * np.arange(16)
GRID_Y = 0.02 + 0.04 * np.arange(25)
LEVELS = np.array([0.015, 0.030, 0.045, 0.060])
DOME = 0.010  # radius of the fingertip's dome (tactgp.robot.gripper.DOME_RADIUS)

# (centre x, centre y, l, d, h, yaw): four well-separated catalogue-sized boxes.
SCENE = np.array([
    [0.15, 0.20, 0.20, 0.060, 0.080, 0.30],
    [0.46, 0.36, 0.16, 0.070, 0.050, 2.00],
    [0.18, 0.64, 0.24, 0.045, 0.060, 1.20],
    [0.48, 0.84, 0.14, 0.060, 0.070, 2.80],
])
SCENE_3 = np.array([
    [0.20, 0.25, 0.25, 0.045, 0.050, 0.90],
    [0.45, 0.55, 0.12, 0.050, 0.070, 0.00],
    [0.25, 0.80, 0.16, 0.060, 0.080, 2.30],
])
SCENE_5 = np.array([
    [0.08, 0.25, 0.24, 0.040, 0.060, 1.50],
    [0.27, 0.20, 0.18, 0.070, 0.080, 1.75],
    [0.50, 0.30, 0.20, 0.060, 0.050, 1.20],
    [0.20, 0.72, 0.22, 0.050, 0.060, 0.40],
    [0.50, 0.82, 0.16, 0.060, 0.070, 2.20],
])


def yaw_distance(a: float, b: float, period: float = math.pi) -> float:
    diff = (a - b) % period
    return min(diff, period - diff)


def slab_entry(o: np.ndarray, v: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Entry distance of rays ``o + t v`` (`m x 2`, local frame) into ``|x| <= half``."""
    t_in = np.full(len(o), -np.inf)
    t_out = np.full(len(o), np.inf)
    for a in range(2):
        if abs(v[a]) < 1e-12:
            outside = np.abs(o[:, a]) > half[a]
            t_in[outside], t_out[outside] = np.inf, -np.inf
            continue
        t1, t2 = (-half[a] - o[:, a]) / v[a], (half[a] - o[:, a]) / v[a]
        t_in = np.maximum(t_in, np.minimum(t1, t2))
        t_out = np.minimum(t_out, np.maximum(t1, t2))
    return np.where((t_out >= t_in) & (t_in >= 0), t_in, np.inf)


def probe_contacts(origins: np.ndarray, direction: np.ndarray, z: float, box: np.ndarray
                   ) -> np.ndarray:
    """Where the probe's leading point is when its dome first touches a box (inf: never).

    The leading point moves from each `m x 2` origin along ``direction`` at height ``z``;
    the dome (a sphere of radius DOME, centre DOME behind the leading point) touches the
    box when its centre comes within DOME of it: in XY, within ``rho`` of the footprint,
    ``rho`` shrinking when the dome passes above the box's top. Returns the leading point's
    distance travelled, `m`.
    """
    cx, cy, l, d, h, yaw = box
    rho2 = DOME**2 - max(z - h, 0.0) ** 2
    if rho2 < 0:
        return np.full(len(origins), np.inf)
    rho = math.sqrt(rho2)
    c, s = math.cos(yaw), math.sin(yaw)
    to_local = np.array([[c, s], [-s, c]])
    o = (origins - direction * DOME - [cx, cy]) @ to_local.T  # dome centres
    v = to_local @ direction
    half = np.array([l, d]) / 2
    # The footprint grown by rho: two slabs and four corner discs.
    entries = [slab_entry(o, v, half + np.array([rho, 0.0])),
               slab_entry(o, v, half + np.array([0.0, rho]))]
    for corner in half * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]):
        b = (o - corner) @ v
        disc = b**2 - (((o - corner) ** 2).sum(1) - rho2)
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        entries.append(np.where((disc >= 0) & (t >= 0), t, np.inf))
    return np.min(entries, axis=0)


def tactile_point_clouds(boxes: np.ndarray, rng: np.random.Generator, noise: float = 0.001
                         ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The four TPCs of a scene and each point's box index, by direction."""
    planes = {  # start point of the rays (the lateral coordinate filled in), direction
        "X+": ((0.0, None), (1.0, 0.0), GRID_Y),
        "Y-": ((None, WS_Y), (0.0, -1.0), GRID_X),
        "X-": ((WS_X, None), (-1.0, 0.0), GRID_Y),
        "Y+": ((None, 0.0), (0.0, 1.0), GRID_X),
    }
    clouds, owners = {}, {}
    for name, (start, direction, lateral) in planes.items():
        direction = np.array(direction)
        origins = np.array([[start[0] if start[0] is not None else u,
                             start[1] if start[1] is not None else u] for u in lateral])
        pts, own = [], []
        for z in LEVELS:
            t = np.stack([probe_contacts(origins, direction, z, b) for b in boxes])
            hit = np.isfinite(t.min(0))
            first = t.argmin(0)[hit]
            xy = origins[hit] + t.min(0)[hit, None] * direction
            xy = xy + rng.normal(0.0, noise, xy.shape)
            pts.append(np.column_stack([xy, np.full(len(xy), z)]))
            own.append(first)
        clouds[name], owners[name] = np.vstack(pts), np.concatenate(own)
    return clouds, owners


def scene_cloud(boxes: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    clouds, owners = tactile_point_clouds(boxes, np.random.default_rng(seed))
    return loc.merge_point_clouds(clouds), np.concatenate(list(owners.values()))


def corners(box: np.ndarray) -> np.ndarray:
    est = ObjectEstimate(centre=np.array([box[0], box[1], 0.0]), size=box[2:5], yaw=box[5])
    return loc.box_vertices(est)[:4, :2]


def footprint_gap(p: np.ndarray, q: np.ndarray) -> float:
    """Distance between two rectangles' footprints `4 x 2` (0 if they overlap)."""
    if overlapping(p, q):
        return 0.0

    def vertex_to_edges(vertices, poly):
        a, b = poly, np.roll(poly, -1, axis=0)
        ab = b - a
        t = np.clip(((vertices[:, None] - a) * ab).sum(-1) / (ab**2).sum(-1), 0.0, 1.0)
        return np.linalg.norm(vertices[:, None] - (a + t[..., None] * ab), axis=-1).min()
    return float(min(vertex_to_edges(p, q), vertex_to_edges(q, p)))


def overlapping(p: np.ndarray, q: np.ndarray) -> bool:
    """Separating-axis test of two convex polygons."""
    for poly in (p, q):
        edges = np.roll(poly, -1, axis=0) - poly
        for n in np.stack([-edges[:, 1], edges[:, 0]], 1):
            if (p @ n).max() < (q @ n).min() or (q @ n).max() < (p @ n).min():
                return False
    return True


def rectangle_boundary(centre, l, d, yaw, per_edge: int = 25) -> np.ndarray:
    est = ObjectEstimate(centre=np.array([*centre, 0.0]), size=np.array([l, d, 0.0]), yaw=yaw)
    c = loc.box_vertices(est)[:4, :2]
    t = np.linspace(0, 1, per_edge)[:, None]
    return np.vstack([c[i] + t * (c[(i + 1) % 4] - c[i]) for i in range(4)])


def numpy_nmi(x: np.ndarray, y: np.ndarray) -> float:
    """I(X; Y) / sqrt(H(X) H(Y)) from the contingency table."""
    _, xi = np.unique(x, return_inverse=True)
    _, yi = np.unique(y, return_inverse=True)
    joint = np.zeros((xi.max() + 1, yi.max() + 1))
    np.add.at(joint, (xi, yi), 1.0)
    p = joint / joint.sum()
    px, py = p.sum(1), p.sum(0)
    nz = p > 0
    mi = (p[nz] * np.log(p[nz] / np.outer(px, py)[nz])).sum()
    hx, hy = -(px * np.log(px)).sum(), -(py * np.log(py)).sum()
    return float(mi / np.sqrt(hx * hy))


# --- min_area_rectangle ---------------------------------------------------------------


@pytest.mark.parametrize("centre,l,d,yaw", [
    ((0.0, 0.0), 0.20, 0.06, 0.0),
    ((0.31, -0.12), 0.26, 0.04, 0.7),
    ((0.5, 0.5), 0.12, 0.09, math.pi / 2),
    ((-0.2, 0.4), 0.18, 0.05, 2.4),
    ((0.1, 0.9), 0.25, 0.045, math.pi - 1e-3),
    ((0.3, 0.3), 0.16, 0.08, 1e-4),
])
def test_min_area_rectangle_recovers_rectangles(centre, l, d, yaw):
    rng = np.random.default_rng(0)
    boundary = rectangle_boundary(centre, l, d, yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    interior = (rng.uniform(-0.5, 0.5, (30, 2)) * [l, d]) @ np.array([[c, s], [-s, c]]) + centre
    got_centre, (got_l, got_d), got_yaw = loc.min_area_rectangle(
        rng.permutation(np.vstack([boundary, interior])))
    np.testing.assert_allclose(got_centre, centre, atol=1e-9)
    assert abs(got_l - l) < 1e-9 and abs(got_d - d) < 1e-9
    assert yaw_distance(got_yaw, yaw) < 1e-9
    assert 0.0 <= got_yaw < math.pi


def test_min_area_rectangle_matches_brute_force_over_angles():
    rng = np.random.default_rng(1)
    angles = np.linspace(0.0, math.pi / 2, 20001)
    step = angles[1] - angles[0]
    rot = np.stack([np.cos(angles), np.sin(angles)], 1)
    perp = np.stack([-np.sin(angles), np.cos(angles)], 1)
    for trial in range(12):
        pts = rng.normal(size=(int(rng.integers(3, 40)), 2)) * rng.uniform(0.1, 1.0, 2)
        area = np.ptp(pts @ rot.T, 0) * np.ptp(pts @ perp.T, 0)
        centre, (l, d), yaw = loc.min_area_rectangle(pts)
        diameter = np.ptp(pts, 0).max() * math.sqrt(2)
        # Each side length changes at most `diameter` per radian, so the grid's best area
        # is within diameter^2 * step of the true minimum.
        assert l * d <= area.min() + 1e-12, trial
        assert area.min() - l * d <= diameter**2 * step, trial
        axes = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
        local = (pts - centre) @ axes.T
        assert np.all(np.abs(local) <= np.array([l, d]) / 2 + 1e-12), trial


def test_min_area_rectangle_invariants():
    rng = np.random.default_rng(2)
    for _ in range(50):
        pts = rng.normal(size=(int(rng.integers(1, 12)), 2)) * rng.uniform(0.01, 1.0, 2)
        _, (l, d), yaw = loc.min_area_rectangle(pts)
        assert 0.0 <= yaw < math.pi
        assert l >= d >= 0.0


def test_min_area_rectangle_degenerate_inputs():
    centre, size, yaw = loc.min_area_rectangle([[0.3, 0.4]])
    np.testing.assert_allclose(centre, [0.3, 0.4])
    assert size == (0.0, 0.0) and yaw == 0.0
    centre, size, yaw = loc.min_area_rectangle([[0.3, 0.4]] * 3)
    np.testing.assert_allclose(centre, [0.3, 0.4])
    assert size == (0.0, 0.0)
    centre, (l, d), yaw = loc.min_area_rectangle([[0.0, 0.0], [0.3, 0.4]])
    np.testing.assert_allclose(centre, [0.15, 0.2], atol=1e-12)
    assert abs(l - 0.5) < 1e-12 and d < 1e-12
    assert abs(yaw - math.atan2(0.4, 0.3)) < 1e-12
    line = np.array([[1.0, -1.0]]) * np.linspace(0, 0.2, 6)[:, None] + [0.1, 0.1]
    centre, (l, d), yaw = loc.min_area_rectangle(line)
    np.testing.assert_allclose(centre, [0.2, 0.0], atol=1e-12)
    assert abs(l - 0.2 * math.sqrt(2)) < 1e-12 and d < 1e-12
    assert abs(yaw - 3 * math.pi / 4) < 1e-12
    # A square has no long edge: its yaw comes back in [0, pi/2).
    _, (l, d), yaw = loc.min_area_rectangle(rectangle_boundary((0, 0), 0.1, 0.1, 2.0))
    assert abs(l - d) < 1e-12 and abs(yaw - (2.0 - math.pi / 2)) < 1e-9


# --- bounding_box, box_vertices -------------------------------------------------------


def test_bounding_box_of_a_box_surface():
    l, d, h, yaw = 0.2, 0.06, 0.07, 2.5
    outline = rectangle_boundary((0.3, 0.5), l, d, yaw)
    points = np.vstack([np.column_stack([outline, np.full(len(outline), z)])
                        for z in (0.01, 0.04, h)])
    est = loc.bounding_box(points, table_z=0.0)
    np.testing.assert_allclose(est.centre, [0.3, 0.5, h / 2], atol=1e-9)
    np.testing.assert_allclose(est.size, [l, d, h], atol=1e-9)
    assert abs(est.yaw - yaw) < 1e-9
    np.testing.assert_array_equal(est.points, points)
    vertices = loc.box_vertices(est)
    assert vertices.shape == (8, 3)
    np.testing.assert_allclose(vertices.mean(0), est.centre, atol=1e-12)
    np.testing.assert_allclose(vertices[:, 2], [0.0] * 4 + [h] * 4, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(vertices[0] - vertices[1]), l, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(vertices[1] - vertices[2]), d, atol=1e-12)
    long_edge = vertices[0, :2] - vertices[1, :2]
    assert abs(yaw_distance(math.atan2(long_edge[1], long_edge[0]), yaw)) < 1e-12
    raised = loc.bounding_box(points + np.array([0, 0, 0.5]), table_z=0.5)
    np.testing.assert_allclose(raised.centre, [0.3, 0.5, 0.5 + h / 2], atol=1e-9)


# --- clustering and localisation of synthetic scenes ----------------------------------


def check_localisation(boxes: np.ndarray, points: np.ndarray, owners: np.ndarray) -> None:
    labels = loc.cluster_point_cloud(points)
    kept = labels >= 0
    assert labels.max() + 1 == len(boxes)
    estimates = loc.localise(points)
    err = loc.localisation_errors(estimates, boxes[:, :2], boxes[:, 5], boxes[:, 2:5])
    assert not err.missed and not err.spurious
    assert np.all(err.centre < 0.020), err.centre
    assert np.all(np.abs(err.size[:, :2]) < 0.020), err.size
    assert np.all(err.yaw < math.radians(10)), np.degrees(err.yaw)
    # Height: the highest probe level whose dome still touches the box.
    top_levels = np.array([LEVELS[LEVELS <= b[4] + DOME].max() for b in boxes])
    est_heights = np.array([estimates[i].size[2] for i in err.estimates])
    np.testing.assert_allclose(est_heights, top_levels[err.targets], atol=1e-12)
    assert loc.is_localised(estimates, boxes[:, :2], boxes[:, 5])
    # Every cluster holds exactly one box's points: a perfect clustering.
    assert loc.clustering_nmi(owners[kept], labels[kept]) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("boxes", [SCENE_3, SCENE], ids=["3 boxes", "4 boxes"])
@pytest.mark.parametrize("seed", [0, 1])
def test_localise_well_separated_scenes(boxes, seed):
    # Well separated: footprints more than one bandwidth apart, so that no mean-shift
    # window spans two objects, and no box hides a whole face of another.
    gaps = [footprint_gap(corners(a), corners(b)) for i, a in enumerate(boxes)
            for b in boxes[i + 1:]]
    assert min(gaps) > loc.DEFAULT_BANDWIDTH
    points, owners = scene_cloud(boxes, seed)
    check_localisation(boxes, points, owners)


def test_localise_five_boxes_partly_hidden():
    # Box 1 stands between boxes 0 and 2, which hide most of its long faces from X+ and
    # X-; boxes 0-2 hide parts of boxes 3-4 from Y+. The half-seen boxes come out up to
    # ~26 mm off centre, but the clustering is perfect and the scene counts as localised.
    points, owners = scene_cloud(SCENE_5, seed=0)
    labels = loc.cluster_point_cloud(points)
    assert labels.max() + 1 == 5
    assert loc.clustering_nmi(owners, labels) == pytest.approx(1.0, abs=1e-12)
    estimates = loc.localise(points)
    err = loc.localisation_errors(estimates, SCENE_5[:, :2], SCENE_5[:, 5])
    assert np.all(err.centre < 0.030) and np.all(err.yaw < math.radians(15))
    assert loc.is_localised(estimates, SCENE_5[:, :2], SCENE_5[:, 5])


def test_every_catalogue_object_alone_is_one_cluster():
    # The default bandwidth's lower bound (see DEFAULT_BANDWIDTH): each catalogue object
    # alone, at any pose, must give one cluster.
    rng = np.random.default_rng(5)
    for spec in load_catalogue().values():
        for k in range(3):
            box = np.array([*rng.uniform([0.2, 0.3], [0.44, 0.7]), spec.length, spec.width,
                            spec.height, rng.uniform(0, math.pi)])
            points, _ = scene_cloud(box[None], k)
            estimates = loc.localise(points)
            assert len(estimates) == 1, (spec.name, box)
            err = loc.localisation_errors(estimates, box[None, :2], box[None, 5],
                                          box[None, 2:5])
            assert err.centre[0] < 0.010 and err.yaw[0] < math.radians(10), (spec.name, err)
            # Grazing contacts put the leading point up to the dome's radius beside a face,
            # so l and d come out up to 2 x 10 mm (plus noise) too large, rarely smaller.
            assert np.all((err.size[0, :2] > -0.005) & (err.size[0, :2] < 0.025)), err.size


def test_stray_points_and_small_clusters_are_noise():
    points, _ = scene_cloud(SCENE, seed=0)
    rng = np.random.default_rng(3)
    strays = np.array([[0.62, 0.98, 0.015], [0.02, 0.98, 0.03], [0.62, 0.60, 0.045]])
    clump4 = np.array([0.60, 0.06, 0.03]) + rng.normal(0, 0.005, (4, 3))
    clump5 = np.array([0.03, 0.42, 0.03]) + rng.normal(0, 0.005, (5, 3))
    cloud = np.vstack([points, strays, clump4, clump5])
    labels = loc.cluster_point_cloud(cloud)
    n = len(points)
    assert np.all(labels[n:n + 7] == -1)
    assert len(set(labels[n + 7:])) == 1 and labels[-1] >= 0
    assert labels.max() + 1 == len(SCENE) + 1
    assert np.all(labels[:n] >= 0) and not set(labels[:n]) & {labels[-1]}
    estimates = loc.localise(cloud)
    assert len(estimates) == len(SCENE) + 1
    assert not loc.is_localised(estimates, SCENE[:, :2], SCENE[:, 5])
    objects_only = [e for k, e in enumerate(estimates) if k != labels[-1]]
    assert loc.is_localised(objects_only, SCENE[:, :2], SCENE[:, 5])
    # With min_cluster_size 4 the clump of 4 is an object too.
    assert loc.cluster_point_cloud(cloud, min_cluster_size=4).max() + 1 == len(SCENE) + 2


def test_mean_shift_modes_agree_with_scikit_learn():
    points, _ = scene_cloud(SCENE, seed=1)
    modes, labels = loc_paper._mean_shift(points[:, :2], loc.DEFAULT_BANDWIDTH)
    theirs = MeanShift(bandwidth=loc.DEFAULT_BANDWIDTH).fit(points[:, :2])
    def by_position(m):
        return m[np.lexsort(m.T[::-1])]
    np.testing.assert_allclose(by_position(modes), by_position(theirs.cluster_centers_),
                               atol=1e-12)
    # On well-separated objects the two labellings (basin / nearest mode) agree.
    assert adjusted_rand_score(theirs.labels_, labels) == 1.0


def test_clustering_ignores_z_and_empty_clouds():
    points, _ = scene_cloud(SCENE, seed=0)
    np.testing.assert_array_equal(loc.cluster_point_cloud(points),
                                  loc.cluster_point_cloud(points[:, :2]))
    assert loc.cluster_point_cloud(np.zeros((0, 3))).shape == (0,)
    assert loc.localise(np.zeros((0, 3))) == []


def test_merge_point_clouds_keeps_sources():
    clouds, _ = tactile_point_clouds(SCENE, np.random.default_rng(0))
    clouds["Y+"] = np.zeros((0, 3))
    merged, sources = loc.merge_point_clouds(clouds, return_sources=True)
    assert merged.shape == (sum(len(c) for c in clouds.values()), 3)
    for name, cloud in clouds.items():
        np.testing.assert_array_equal(merged[sources == name], cloud)
    merged, sources = loc.merge_point_clouds([clouds["X+"], [], clouds["X-"]],
                                             return_sources=True)
    np.testing.assert_array_equal(np.unique(sources), [0, 2])
    np.testing.assert_array_equal(merged, np.vstack([clouds["X+"], clouds["X-"]]))
    assert loc.merge_point_clouds({}).shape == (0, 3)


# --- NMI ------------------------------------------------------------------------------


def test_clustering_nmi_matches_numpy_formula():
    rng = np.random.default_rng(4)
    for _ in range(10):
        truth = rng.integers(0, 5, 200)
        clusters = np.where(rng.random(200) < 0.7, truth, rng.integers(-1, 6, 200))
        kept = clusters != -1
        expected = numpy_nmi(truth[kept], clusters[kept])
        assert abs(loc.clustering_nmi(truth, clusters) - expected) < 1e-12
    names = np.array(["box", "bar", "crate"])[rng.integers(0, 3, 50)]
    perfect = np.unique(names, return_inverse=True)[1] * 7 + 1
    assert loc.clustering_nmi(names, perfect) == 1.0
    assert loc.clustering_nmi(names, np.where(np.arange(50) % 9 == 0, -1, perfect)) == 1.0
    assert loc.clustering_nmi(names, np.full(50, -1)) == 0.0


# --- matching and the localised criterion ---------------------------------------------


def estimate(x: float, y: float, yaw: float, size=(0.2, 0.06, 0.06)) -> ObjectEstimate:
    return ObjectEstimate(centre=np.array([x, y, 0.03]), size=np.array(size), yaw=yaw)


TRUE_XY = np.array([[0.1, 0.1], [0.4, 0.5], [0.2, 0.8]])
TRUE_YAW = np.array([0.02, 1.0, 3.1])


def test_hungarian_matching_and_errors():
    ests = [estimate(0.21, 0.81, 3.12), estimate(0.11, 0.10, math.pi - 0.03),
            estimate(0.40, 0.52, 1.1)]
    matches = loc.match_objects(ests, TRUE_XY, TRUE_YAW)
    assert [(m.estimate, m.target) for m in matches] == [(1, 0), (2, 1), (0, 2)]
    np.testing.assert_allclose([m.centre_error for m in matches],
                               [0.01, 0.02, math.sqrt(2) * 0.01], atol=1e-12)
    # 0.02 against pi - 0.03: 0.05 apart modulo pi, not pi - 0.05.
    np.testing.assert_allclose([m.yaw_error for m in matches], [0.05, 0.1, 0.02], atol=1e-12)
    assert loc.is_localised(ests, TRUE_XY, TRUE_YAW)
    # The pairs minimise the total distance: greedy nearest-first would pair (0.06, 0)
    # with the object at (0.1, 0) and leave 0.16 for the other pair.
    pair = loc.match_objects([estimate(0.06, 0, 0), estimate(0.16, 0, 0)],
                             [[0.0, 0.0], [0.1, 0.0]], [0.0, 0.0])
    assert [(m.estimate, m.target) for m in pair] == [(0, 0), (1, 1)]


def test_missed_and_spurious_objects_are_not_localised():
    ests = [estimate(0.11, 0.10, 0.0), estimate(0.40, 0.52, 1.0)]
    err = loc.localisation_errors(ests, TRUE_XY, TRUE_YAW)
    assert err.missed == [2] and err.spurious == []
    assert not loc.is_localised(ests, TRUE_XY, TRUE_YAW)
    ests = [*ests, estimate(0.2, 0.8, 3.1), estimate(0.6, 0.9, 0.0)]
    err = loc.localisation_errors(ests, TRUE_XY, TRUE_YAW)
    assert err.missed == [] and err.spurious == [3]
    assert not loc.is_localised(ests, TRUE_XY, TRUE_YAW)


def test_localised_tolerances():
    base = [estimate(*TRUE_XY[j], TRUE_YAW[j]) for j in range(3)]
    assert loc.is_localised(base, TRUE_XY, TRUE_YAW)
    off = [*base[:2], estimate(0.2 + 0.031, 0.8, 3.1)]
    assert not loc.is_localised(off, TRUE_XY, TRUE_YAW)
    assert loc.is_localised([*base[:2], estimate(0.229, 0.8, 3.1)], TRUE_XY, TRUE_YAW)
    # 3.1 + 16 degrees wraps past pi to 0.12: still 16 degrees off.
    turned = [*base[:2], estimate(0.2, 0.8, (3.1 + math.radians(16)) % math.pi)]
    assert not loc.is_localised(turned, TRUE_XY, TRUE_YAW)
    turned = [*base[:2], estimate(0.2, 0.8, (3.1 + math.radians(14)) % math.pi)]
    assert loc.is_localised(turned, TRUE_XY, TRUE_YAW)


def test_near_square_objects_compare_yaw_modulo_half_pi():
    sizes = np.array([[0.10, 0.095, 0.05]])
    ests = [estimate(0.1, 0.1, 0.5 + math.pi / 2 - 0.01, size=(0.1, 0.1, 0.05))]
    err = loc.localisation_errors(ests, [[0.1, 0.1]], [0.5], sizes)
    np.testing.assert_allclose(err.yaw, [0.01], atol=1e-12)
    np.testing.assert_allclose(err.size, [[0.0, 0.005, 0.0]], atol=1e-12)
    assert loc.is_localised(ests, [[0.1, 0.1]], [0.5], sizes)
    err = loc.localisation_errors(ests, [[0.1, 0.1]], [0.5])
    np.testing.assert_allclose(err.yaw, [math.pi / 2 - 0.01], atol=1e-12)
    assert err.size is None
    assert not loc.is_localised(ests, [[0.1, 0.1]], [0.5])


# --- bad input ------------------------------------------------------------------------


@pytest.mark.parametrize("call,words", [
    (lambda: loc.cluster_point_cloud([[0.0, np.nan, 0.0]]), ["points", "nan"]),
    (lambda: loc.cluster_point_cloud(np.zeros((3, 4))), ["points", "(3, 4)"]),
    (lambda: loc.cluster_point_cloud(np.zeros(3)), ["points", "(3,)"]),
    (lambda: loc.cluster_point_cloud(np.zeros((3, 3)), bandwidth=0.0), ["bandwidth", "0.0"]),
    (lambda: loc.cluster_point_cloud(np.zeros((3, 3)), bandwidth=-0.1), ["bandwidth", "-0.1"]),
    (lambda: loc.cluster_point_cloud(np.zeros((3, 3)), bandwidth=np.inf), ["bandwidth", "inf"]),
    (lambda: loc.cluster_point_cloud(np.zeros((3, 3)), bandwidth="wide"), ["bandwidth", "wide"]),
    (lambda: loc.cluster_point_cloud(np.zeros((3, 3)), min_cluster_size=0),
     ["min_cluster_size", "0"]),
    (lambda: loc.cluster_point_cloud(np.zeros((3, 3)), min_cluster_size=2.5),
     ["min_cluster_size", "2.5"]),
    (lambda: loc.localise([[0.0, 0.0, np.inf]]), ["point_cloud", "inf"]),
    (lambda: loc.min_area_rectangle(np.zeros((0, 2))), ["xy", "empty"]),
    (lambda: loc.min_area_rectangle(np.zeros((4, 3))), ["xy", "(4, 3)"]),
    (lambda: loc.bounding_box([[0.0, 0.0, -0.1]]), ["table", "-0.1"]),
    (lambda: loc.merge_point_clouds({"X+": [[0.0, 0.0]]}), ["clouds['X+']", "(1, 2)"]),
    (lambda: loc.merge_point_clouds([np.zeros((1, 3)), [[np.nan] * 3]]), ["clouds[1]", "nan"]),
    (lambda: loc.merge_point_clouds("X+"), ["clouds", "str"]),
    (lambda: loc.clustering_nmi([0, 1], [0]), ["true_labels", "(2,)", "(1,)"]),
    (lambda: loc.clustering_nmi([0, 1], [0.5, 1.0]), ["cluster_labels", "float"]),
    (lambda: loc.match_objects([], [[0.0, 0.0]], [0.0, 1.0]), ["true_yaws", "2"]),
    (lambda: loc.match_objects([], [[0.0, 0.0]], [0.0], [[0.1, 0.1]]), ["true_sizes", "(1, 2)"]),
    (lambda: loc.is_localised([], [[0.0, 0.0]], [0.0], centre_tolerance=-1.0),
     ["centre_tolerance", "-1.0"]),
])
def test_bad_input_names_the_value(call, words):
    with pytest.raises(InvalidInputError) as info:
        call()
    message = str(info.value)
    for word in words:
        assert word in message, message


# --- the tactile method: probe directions, free paths, face-fitted boxes -----------------


def tactile_scan(boxes: np.ndarray, seed: int = 0, noise: float = 0.001):
    """Contacts, their probe directions, owners and every probe's free path (start, end)."""
    rng = np.random.default_rng(seed)
    planes = {"X+": ((0.0, None), (1.0, 0.0), GRID_Y, WS_X),
              "Y-": ((None, WS_Y), (0.0, -1.0), GRID_X, WS_Y),
              "X-": ((WS_X, None), (-1.0, 0.0), GRID_Y, WS_X),
              "Y+": ((None, 0.0), (0.0, 1.0), GRID_X, WS_Y)}
    pts, names, owners, free = [], [], [], []
    for name, (start, direction, lateral, width) in planes.items():
        direction = np.array(direction)
        origins = np.array([[start[0] if start[0] is not None else u,
                             start[1] if start[1] is not None else u] for u in lateral])
        for z in LEVELS:
            t = np.stack([probe_contacts(origins, direction, z, b) for b in boxes])
            hit = t.min(0) <= width
            ends = origins + np.minimum(t.min(0), width)[:, None] * direction
            zs = np.full(len(origins), z)
            free.extend(np.stack([np.column_stack([origins, zs]),
                                  np.column_stack([ends, zs])], axis=1))
            xy = ends[hit] + rng.normal(0.0, noise, (int(hit.sum()), 2))
            pts.append(np.column_stack([xy, np.full(len(xy), z)]))
            names += [name] * int(hit.sum())
            owners.append(t.argmin(0)[hit])
    return np.vstack(pts), np.array(names), np.concatenate(owners), np.array(free)


def two_boxes_apart(gap: float, yaw_a: float, yaw_b: float) -> np.ndarray:
    a = np.array([0.25, 0.5, 0.22, 0.05, 0.06, yaw_a])
    b = np.array([0.25, 0.5, 0.18, 0.06, 0.08, yaw_b])
    for dx in np.arange(0.05, 0.4, 0.0005):
        b[0] = a[0] + dx
        if footprint_gap(corners(a), corners(b)) >= gap:
            break
    return np.array([a, b])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tactile_two_boxes_20_mm_apart(seed):
    boxes = two_boxes_apart(0.020, 1.5, 0.2)
    pts, names, _, free = tactile_scan(boxes, seed)
    est = loc.localise(pts, directions=names, free_segments=free)
    assert len(est) == 2
    err = loc.localisation_errors(est, boxes[:, :2], boxes[:, 5], boxes[:, 2:5])
    assert np.all(err.centre < 0.005), err.centre
    assert np.all(np.degrees(err.yaw) < 3.0), np.degrees(err.yaw)
    # No grazing-dome inflation: l and d within 3 mm (the paper's box is wider).
    assert np.all(np.abs(err.size[:, :2]) < 0.003), err.size


@pytest.mark.parametrize("seed", [0, 1])
def test_tactile_five_boxes_with_hidden_faces(seed):
    pts, names, _, free = tactile_scan(SCENE_5, seed)
    est = loc.localise(pts, directions=names, free_segments=free)
    assert len(est) == 5
    assert loc.is_localised(est, SCENE_5[:, :2], SCENE_5[:, 5], SCENE_5[:, 2:5])
    err = loc.localisation_errors(est, SCENE_5[:, :2], SCENE_5[:, 5], SCENE_5[:, 2:5])
    assert np.all(np.degrees(err.yaw) < 2.0), np.degrees(err.yaw)


def test_face_fit_keeps_yaw_with_a_face_hidden():
    # A bar 30 mm from a bigger parallel box that hides its east face from X- probes.
    yaw = math.pi / 2 + 0.15
    boxes = np.array([[0.30, 0.50, 0.20, 0.05, 0.06, yaw], [0.40, 0.50, 0.26, 0.09, 0.09, yaw]])
    pts, names, owners, _ = tactile_scan(boxes, 0)
    mine = owners == 0
    assert not np.any(names[mine] == "X-")  # the face is indeed hidden
    fit = loc.fit_box_faces(pts[mine], names[mine])
    assert yaw_distance(fit.yaw, yaw) < math.radians(1.0)
    assert np.linalg.norm(fit.centre - boxes[0, :2]) < 0.003
    assert fit.length == pytest.approx(0.20, abs=0.003)
    assert fit.width == pytest.approx(0.05, abs=0.003)


def test_face_fit_ignores_a_missing_corner():
    # Contacts on a rectangle's faces, each labelled with a direction that sees it; one
    # corner's contacts removed: the face fit still finds the rectangle.
    l, d, yaw = 0.20, 0.06, 0.5
    u, v = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    centre = np.array([0.3, 0.5])
    pts, dirs = [], []
    for s_u in np.linspace(-l / 2, l / 2, 11):
        for sign, name in ((1, "Y-"), (-1, "Y+")):  # faces with normals +v, -v
            pts.append(centre + s_u * u + sign * d / 2 * v)
            dirs.append(name)
    for s_v in np.linspace(-d / 2, d / 2, 4):
        for sign, name in ((1, "X-"), (-1, "X+")):  # faces with normals +u, -u
            pts.append(centre + sign * l / 2 * u + s_v * v)
            dirs.append(name)
    pts, dirs = np.array(pts), np.array(dirs)
    keep = ((pts - centre) @ u < l / 2 - 0.05) | ((pts - centre) @ v < 0)
    fit = loc.fit_box_faces(pts[keep], dirs[keep], dome_radius=0.0)
    assert yaw_distance(fit.yaw, yaw) < math.radians(0.2)
    assert np.linalg.norm(fit.centre - centre) < 1e-3
    assert fit.length == pytest.approx(l, abs=1e-3)


def test_free_space_violations_count_paths_through_the_box():
    fit = loc.fit_box_faces(rectangle_boundary((0.3, 0.5), 0.2, 0.1, 0.0, 9),
                            np.array(["X+"] * 36), dome_radius=0.0)
    segments = np.array([
        [[0.0, 0.50, 0.03], [0.64, 0.50, 0.03]],  # straight through
        [[0.0, 0.50, 0.03], [0.20, 0.50, 0.03]],  # stops at the face
        [[0.0, 0.60, 0.03], [0.64, 0.60, 0.03]],  # passes beside
        [[0.0, 0.50, 0.09], [0.64, 0.50, 0.09]],  # passes above the highest contact
    ])
    assert loc.free_space_violations(fit, segments, top=0.06) == 1


def test_paper_method_is_mean_shift_then_minimum_area_boxes():
    pts, names, _, free = tactile_scan(SCENE, 0)
    labels = loc.cluster_point_cloud(pts, loc.DEFAULT_BANDWIDTH)
    paper, paper_labels = loc.localise(pts, method="paper", directions=names,
                                       return_labels=True)
    np.testing.assert_array_equal(paper_labels, labels)
    for k, e in enumerate(paper):
        ref = loc.bounding_box(pts[labels == k])
        np.testing.assert_allclose(e.centre, ref.centre)
        assert e.yaw == pytest.approx(ref.yaw)
    with pytest.raises(InvalidInputError, match="method"):
        loc.localise(pts, method="kmeans")
    with pytest.raises(InvalidInputError, match="directions"):
        loc.localise(pts, directions=["up"] * len(pts), free_segments=free)


# --- the re-cut: objects side by side closer than the fingertip can enter ----------------


def side_by_side(gap: float, yaw: float, shift: float) -> np.ndarray:
    """A 220 x 45 mm bar and a 180 x 60 mm block, parallel, ``gap`` apart across their long
    faces, the block's centre ``shift`` along the bar from the bar's."""
    u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-u[1], u[0]])
    a = np.array([0.30, 0.50, 0.22, 0.045, 0.06, yaw])
    cb = a[:2] + v * (0.045 / 2 + gap + 0.06 / 2) + u * shift
    return np.array([a, [cb[0], cb[1], 0.18, 0.06, 0.08, yaw]])


@pytest.mark.parametrize("gap", [0.008, 0.012])
@pytest.mark.parametrize(("yaw", "shift"), [(0.3, 0.0), (0.3, 0.03), (2.0, 0.0), (1.2, 0.03)])
def test_recut_separates_objects_side_by_side(gap, yaw, shift):
    # Gaps narrower than the 20 mm dome: no probe enters them, and the contacts of the two
    # faces that face each other are never made. Without the re-cut, these come out as one
    # box around both, or as two boxes cut across both (checked below for one case).
    boxes = side_by_side(gap, yaw, shift)
    pts, names, _, free = tactile_scan(boxes, 0)
    est = loc.localise(pts, directions=names, free_segments=free, recut=True)
    assert len(est) == 2
    err = loc.localisation_errors(est, boxes[:, :2], boxes[:, 5], boxes[:, 2:5])
    assert np.all(err.centre < 0.010), err.centre
    assert np.all(np.degrees(err.yaw) < 2.0), np.degrees(err.yaw)


@pytest.mark.parametrize(("yaw", "shift"), [(0.3, 0.0), (0.3, 0.03), (1.2, 0.03)])
def test_without_the_recut_objects_side_by_side_are_not_localised(yaw, shift):
    boxes = side_by_side(0.008, yaw, shift)
    pts, names, _, free = tactile_scan(boxes, 0)
    est = loc.localise(pts, directions=names, free_segments=free)
    assert not loc.is_localised(est, boxes[:, :2], boxes[:, 5], boxes[:, 2:5])


@pytest.mark.parametrize(("boxes", "seed"), [(SCENE, 0), (SCENE_3, 1), (SCENE_5, 0),
                                              (SCENE_5, 2)])
def test_recut_leaves_separate_objects_as_they_were(boxes, seed):
    pts, names, _, free = tactile_scan(boxes, seed)
    _, plain = loc.localise(pts, directions=names, free_segments=free, return_labels=True)
    _, recut = loc.localise(pts, directions=names, free_segments=free, recut=True,
                            return_labels=True)
    assert adjusted_rand_score(plain, recut) == pytest.approx(1.0)


def test_box_cost_truncates_each_contact_at_the_tolerance():
    # 12 contacts exactly on the faces of a 200 x 60 mm rectangle, each touched head-on
    # (no dome offset): the faces pass through them, every residual is 0, and what is left
    # is the tie-break's price of the footprint, 0.1 tol^2 per square decimetre (1.2 dm^2).
    l, d = 0.20, 0.06
    along = np.array([-0.06, 0.0, 0.06])
    xy = np.concatenate([
        np.column_stack([np.full(3, -l / 2), along / 3]),  # west face, from X+
        np.column_stack([np.full(3, l / 2), along / 3]),  # east face, from X-
        np.column_stack([along, np.full(3, -d / 2)]),  # south face, from Y+
        np.column_stack([along, np.full(3, d / 2)]),  # north face, from Y-
    ])
    names = ["X+"] * 3 + ["X-"] * 3 + ["Y+"] * 3 + ["Y-"] * 3
    tol = loc.DEFAULT_FIT_TOLERANCE
    cost, fit = loc.box_cost(xy, names)
    assert cost == pytest.approx(0.1 * tol**2 * 1.2, rel=1e-9)
    assert fit.length == pytest.approx(l) and fit.width == pytest.approx(d)
    base = cost
    # One more contact from X+ 25 mm inside the west face (more than 2 tol, so the face
    # is not pulled towards it): it lies off every face it could have touched and costs
    # exactly tol^2, whatever its distance.
    for depth in (0.025, 0.040):
        extra = np.vstack([xy, [[-l / 2 + depth, 0.0]]])
        cost, _ = loc.box_cost(extra, [*names, "X+"])
        assert cost - base == pytest.approx(tol**2, rel=1e-9)


def test_subset_costs_agree_with_one_fit_at_a_time():
    # The batched cost of subsets at given yaws is the single fit's cost at its own yaw.
    pts, names, owners, _ = tactile_scan(SCENE_5, 3)
    dirs = np.array([loc.DIRECTION_VECTORS[n] for n in names])
    rng = np.random.default_rng(0)
    masks = np.stack([owners == 0, owners == 2, (owners <= 1) & (rng.random(len(owners)) < .7)])
    for mask in masks:
        cost, fit = loc.box_cost(pts[mask], dirs[mask])
        batched = loc.subset_costs(pts[:, :2], dirs, np.array([fit.yaw]), mask[None])
        assert batched[0, 0] == pytest.approx(cost, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize(("option", "value"), [
    ("split_penalty", -1.0), ("split_penalty", float("nan")), ("split_penalty", "high"),
    ("recut_distance", 0.0), ("recut_distance", -0.1), ("recut_distance", float("nan")),
    ("recut_distance", "far")])
def test_recut_bad_setting_names_itself(option, value):
    pts, names, _, free = tactile_scan(SCENE_3, 0)
    with pytest.raises(InvalidInputError, match=option):
        loc.localise(pts, directions=names, free_segments=free, recut=True,
                     **{option: value})


def ends_only_pair():
    """A 260 x 45 mm bar (y 370.5..415.5 mm) and a 200 x 70 mm block (y 433..503 mm) side
    by side at yaw 0, 17.5 mm apart, touched head-on on their end faces and near the ends
    of their outer long faces only; and those contacts cut across both objects into west
    and east ends, as mean-shift cut such a pair on the hard study's tuning seed 214 (where
    each half's few contacts also fit a slanted box, and the scene is still lost)."""
    bar = [((0.084, 0.38), "X+"), ((0.084, 0.40), "X+"), ((0.344, 0.38), "X-"),
           ((0.344, 0.40), "X-"), ((0.12, 0.3705), "Y+"), ((0.30, 0.3705), "Y+")]
    block = [((0.109, 0.45), "X+"), ((0.109, 0.49), "X+"), ((0.309, 0.45), "X-"),
             ((0.309, 0.49), "X-"), ((0.12, 0.503), "Y-"), ((0.30, 0.503), "Y-")]
    xy = np.array([p for p, _ in bar + block])
    names = [n for _, n in bar + block]
    pts = np.column_stack([xy, np.full(len(xy), 0.03)])
    return pts, names, np.repeat([0, 1], 6), (xy[:, 0] > 0.2).astype(int)


def test_recut_pairs_the_two_ends_of_a_pair_cut_across():
    # The two ends' nearest contacts are 180 mm apart: beyond the merge's 125 mm, within
    # the re-cut's 200 mm. Each end holds both objects' end faces, 25 mm apart along X, so
    # one box explains neither (about 1.3 tol^2 each); cut along the pair, the union is
    # the two objects, explained exactly.
    pts, names, owner, ends = ends_only_pair()
    dirs = np.array([loc.DIRECTION_VECTORS[n] for n in names])
    free = np.zeros((0, 2, 3))
    assert loc.DEFAULT_RECUT_DISTANCE == pytest.approx(0.2)
    labels = loc.recut_clusters(pts, dirs, ends, free)
    assert adjusted_rand_score(owner, labels) == pytest.approx(1.0)
    # with the merge's distance the two ends are no neighbours, and are left as they were
    near = loc.recut_clusters(pts, dirs, ends, free, recut_distance=loc.DEFAULT_MERGE_DISTANCE)
    assert adjusted_rand_score(ends, near) == pytest.approx(1.0)


def test_recut_shares_out_a_cluster_bridging_two_objects():
    # Two 200 x 40 mm bars end to end, 80 mm apart (a probe line runs through the gap).
    # The north-face contacts within 100 mm of the gap, of both bars, given as a third
    # cluster: one face line of 200 mm, 2 mm wide, as mean-shift can leave a fragment that
    # spans a gap. No merge takes it (each union with a bar would cover the free probe
    # path through the gap) and no cut makes objects of it (one face); shared out, each
    # contact to the bar whose north face it lies on, it is the two bars.
    boxes = np.array([[0.18, 0.50, 0.20, 0.04, 0.06, 0.0], [0.46, 0.50, 0.20, 0.04, 0.08, 0.0]])
    pts, names, owners, free = tactile_scan(boxes, 0)
    bridge = (names == "Y-") & (np.abs(pts[:, 0] - 0.32) < 0.10)
    labels = np.where(bridge, 2, owners)
    dirs = np.array([loc.DIRECTION_VECTORS[n] for n in names])
    assert loc.box_cost(pts[bridge], dirs[bridge])[1].width < 2 * loc.DEFAULT_FIT_TOLERANCE
    assert set(owners[bridge]) == {0, 1}
    out = loc.recut_clusters(pts, dirs, labels, free)
    assert adjusted_rand_score(owners, out) == pytest.approx(1.0)



def test_face_distance_beyond_a_face_counts_by_its_weight():
    # A 200 x 60 mm rectangle at the origin, yaw 0. A contact from Y- (moving -y, so it can
    # touch the north face, y = +30 mm) at x 140 mm, y 40 mm: 10 mm off the face's line
    # and 40 mm beyond its east end. Its distance is hypot(10, 40) mm; with the distance
    # beyond the end weighted 0.25, hypot(10, 10) mm. The east face (x = +100 mm) faces
    # +x, and a probe moving -y cannot touch it.
    fit = loc.FaceFit(centre=np.zeros(2), length=0.2, width=0.06, yaw=0.0, axes=np.eye(2),
                      half=np.array([0.1, 0.03]), residuals=np.zeros(0), faces_seen=4)
    xy, dirs = np.array([[0.14, 0.04]]), np.array([[0.0, -1.0]])
    assert loc_tactile._face_distances(xy, dirs, fit)[0] == pytest.approx(math.hypot(.01, .04))
    assert loc_tactile._face_distances(xy, dirs, fit, 0.25)[0] == pytest.approx(
        math.hypot(0.01, 0.01))
    # a contact over the face: the weight does not matter
    over = np.array([[0.05, 0.037]])
    for w in (1.0, 0.25):
        assert loc_tactile._face_distances(over, dirs, fit, w)[0] == pytest.approx(0.007)

#: Contacts of a touching pair, as the hard study's touching tuning seed 214 left them
#: before the re-cut (max variance, five probe levels): a 180 x 70 mm box (owner 0) and a
#: 220 x 50 mm bar (owner 1) touching it, 0.2 mm apart. Rows: (cluster, owner, probe
#: direction, contacts x, y, z in mm). Cluster 0 is most of the box, whose face box ends
#: 55 mm short of the box's end; cluster 2 a fragment: the box's end and two of the
#: bar's contacts; cluster 1 the rest of the bar.
TOUCHING_FRAGMENT = [
    (0, 0, "X+", [(485.3, 140.0, 15), (506.2, 100.0, 75), (527.1, 60.0, 15), (527.1, 60.0, 75),
        (506.2, 100.0, 45), (485.3, 140.0, 60), (506.2, 100.0, 15), (527.1, 60.0, 45)]),
    (0, 0, "X-", [(566.9, 140.0, 15), (546.0, 180.0, 75), (587.7, 100.0, 75), (596.1, 60.0, 15),
        (596.1, 60.0, 75), (546.0, 180.0, 30), (587.7, 100.0, 45), (566.9, 140.0, 60),
        (587.7, 100.0, 15), (596.1, 60.0, 45)]),
    (0, 0, "Y+", [(540.0, 37.1, 15), (540.0, 37.1, 75), (580.0, 54.2, 45), (500.0, 102.7, 45),
        (580.0, 54.2, 75), (580.0, 54.2, 15), (500.0, 102.7, 15), (500.0, 102.7, 75)]),
    (2, 0, "X+", [(464.4, 180.0, 75), (494.6, 220.0, 75)]),
    (2, 0, "Y-", [(460.0, 197.2, 75)]),
    (2, 1, "Y-", [(460.0, 221.8, 15), (460.0, 221.8, 45)]),
    (2, 0, "X-", [(525.1, 220.0, 15), (525.1, 220.0, 75), (525.1, 220.0, 45)]),
    (2, 0, "Y+", [(460.0, 179.3, 75), (460.0, 179.3, 15), (460.0, 179.3, 45)]),
    (1, 1, "X+", [(264.1, 220.0, 15), (399.3, 180.0, 30), (264.1, 220.0, 45)]),
    (1, 1, "Y-", [(300.0, 269.3, 15), (420.0, 233.5, 30), (300.0, 268.6, 60)]),
    (1, 1, "X-", [(355.1, 260.0, 45), (355.1, 260.0, 15)]),
    (1, 1, "Y+", [(300.0, 216.3, 15), (380.0, 192.6, 15), (260.0, 228.2, 15), (420.0, 180.9, 30),
        (340.0, 204.5, 45), (260.0, 228.2, 45), (300.0, 217.1, 60), (340.0, 204.5, 15),
        (380.0, 192.6, 45)]),
]
#: The one free probe path that matters there: X+ at y 220 mm, 75 mm up, up to its contact
#: with the box's end (x 494.6 mm).
TOUCHING_FRAGMENT_FREE = [[[0.0, 0.220, 0.075], [0.495, 0.220, 0.075]]]


def test_recut_shares_out_a_fragment_by_the_boxes_it_would_make(monkeypatch):
    # The fragment's box-end contacts lie 37-59 mm beyond the short face box of their own
    # object, and some of them nearer the bar's box than the box's: shared out by those
    # boxes' nearest faces, the box's contacts go partly to the bar and the move does
    # not pay. Merged into the box whole, the bar's two contacts slant the box across the
    # free path. Refitting each taker's box with what it took and sharing out again by
    # the refitted boxes gives the two objects (cost 19.4 -> 12.4 tol^2).
    rows = [(c, o, d, p) for c, o, d, ps in TOUCHING_FRAGMENT for p in ps]
    pts = np.array([p for *_, p in rows]) / 1000.0
    dirs = np.array([loc.DIRECTION_VECTORS[d] for _, _, d, _ in rows])
    labels = np.array([c for c, *_ in rows])
    owners = np.array([o for _, o, *_ in rows])
    free = np.array(TOUCHING_FRAGMENT_FREE)
    out = loc.recut_clusters(pts, dirs, labels, free)
    assert adjusted_rand_score(owners, out) == pytest.approx(1.0)
    # by the current boxes' faces only, the fragment stays
    monkeypatch.setattr(loc_tactile, "_SHARE_REFITS", 0)
    kept = loc.recut_clusters(pts, dirs, labels, free)
    assert adjusted_rand_score(labels, kept) == pytest.approx(1.0)
