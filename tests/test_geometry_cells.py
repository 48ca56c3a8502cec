import numpy as np
import pytest

from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.region import Region

HOLED = Region.from_vertices([[0, 0], [10, 0], [10, 10], [0, 10]], [[[4, 4], [6, 4], [6, 6], [4, 6]]])
REGIONS = [Region.from_preset("square"), Region.from_preset("notch"), Region.from_preset("L-obstacle"), HOLED]


def areas(c):
    e = c.edges
    return 0.5 * np.bincount(c.owner, e[:, 0] * e[:, 3] - e[:, 2] * e[:, 1], minlength=c.n)


@pytest.fixture(params=["voronoi", "delaunay"])
def qhull_path(request, monkeypatch):
    import hetcov.geometry.cells as cells_mod
    monkeypatch.setattr(cells_mod, "VORONOI_MAX", 10 ** 9 if request.param == "voronoi" else 0)
    return request.param


@pytest.mark.parametrize("region", REGIONS, ids=lambda r: r.name or "holed")
@pytest.mark.parametrize("n", [1, 2, 3, 15, 200])
def test_cells_partition_region(region, n, qhull_path):
    rng = np.random.default_rng(n)
    p = rng.uniform(-1, 11, (n, 2))
    c = voronoi_cells(p, region)
    a = areas(c)
    assert a.sum() == pytest.approx(region.area, rel=1e-13)
    assert np.all(a >= -1e-12)
    geo = np.array([g.area for g in c.geometries()])
    np.testing.assert_allclose(a, geo, atol=1e-11)


def test_edges_closed_loops():
    rng = np.random.default_rng(5)
    p = rng.uniform(0, 10, (30, 2))
    c = voronoi_cells(p, Region.from_preset("L-obstacle"))
    for i in range(c.n):
        e = c.edges[c.owner == i]
        if len(e) == 0:
            continue
        # every start point has a matching end point (loops close)
        d = np.linalg.norm(e[:, None, :2] - e[None, :, 2:], axis=2).min(axis=1)
        assert d.max() < 1e-9


def test_known_configuration_neighbours():
    # 2 x 2 grid in the square: 4 quadrant cells, diagonal pairs touch only in a point
    p = np.array([[2.5, 2.5], [7.5, 2.5], [2.5, 7.5], [7.5, 7.5]])
    c = voronoi_cells(p, Region.from_preset("square"))
    assert c.neighbours.tolist() == [[0, 1], [0, 2], [1, 3], [2, 3]]
    np.testing.assert_allclose(areas(c), 25.0, rtol=1e-14)
    # orientation: interior on the left of every edge -> generator on the left
    own = p[c.owner]
    cross = (c.edges[:, 2] - c.edges[:, 0]) * (own[:, 1] - c.edges[:, 1]) \
        - (c.edges[:, 3] - c.edges[:, 1]) * (own[:, 0] - c.edges[:, 0])
    assert np.all(cross > 0)


def test_collinear_and_small_n():
    sq = Region.from_preset("square")
    p = np.array([[1.0, 5.0], [3.0, 5.0], [6.0, 5.0], [9.0, 5.0]])
    c = voronoi_cells(p, sq)
    np.testing.assert_allclose(areas(c), [20, 25, 30, 25], rtol=1e-13)
    assert c.neighbours.tolist() == [[0, 1], [1, 2], [2, 3]]
    c1 = voronoi_cells(np.array([[3.0, 3.0]]), sq)
    np.testing.assert_allclose(areas(c1), [100.0])
    c2 = voronoi_cells(np.array([[0.0, 0.0], [10.0, 10.0]]), sq)
    np.testing.assert_allclose(areas(c2), [50.0, 50.0])
    c0 = voronoi_cells(np.zeros((0, 2)), sq)
    assert c0.n == 0 and len(c0.edges) == 0


def test_duplicates_lowest_index_owns():
    sq = Region.from_preset("square")
    p = np.array([[2.0, 2.0], [8.0, 8.0], [2.0, 2.0]])
    c = voronoi_cells(p, sq)
    np.testing.assert_allclose(areas(c), [50, 50, 0], atol=1e-12)
    assert c.neighbours.tolist() == [[0, 1]]
    np.testing.assert_allclose([g.area for g in c.geometries()], [50, 50, 0], atol=1e-12)


def test_points_outside_region():
    lob = Region.from_preset("L-obstacle")
    p = np.array([[1.0, 7.0], [6.0, 6.0], [5.0, 2.0], [-20.0, 5.0]])  # 0 in the obstacle, 3 far out
    c = voronoi_cells(p, lob)
    a = areas(c)
    assert a.sum() == pytest.approx(lob.area)
    assert a[3] == 0 and a[0] > 0


def test_boundary_points(qhull_path):
    # points on the boundary and on corners (the "unit square" start of the thesis)
    p = np.array([[0.1 * (i % 4), 0.1 * np.floor(i / np.sqrt(15))] for i in range(1, 16)])
    c = voronoi_cells(p, Region.from_preset("square"))
    assert areas(c).sum() == pytest.approx(100.0, rel=1e-13)


def test_invalid_points():
    with pytest.raises(ValueError):
        voronoi_cells(np.array([[np.nan, 1.0]]), Region.from_preset("square"))


def test_nearly_coincident_and_outside_points_square(qhull_path):
    sq = Region.from_preset("square")
    p = np.array([[5.0, 5.0], [5.0 + 1e-14, 5.0], [2.0, 8.0], [12.0, 5.0], [-1.0, -1.0]])
    c = voronoi_cells(p, sq)
    a = areas(c)
    assert a.sum() == pytest.approx(100.0, rel=1e-12)
    assert np.all(a >= -1e-12)


def test_degenerate_grid_cocircular(qhull_path):
    # a regular grid: every Voronoi vertex is shared by 4 cells (cocircular Delaunay quads)
    g = np.stack(np.meshgrid(np.arange(5) * 2 + 1.0, np.arange(5) * 2 + 1.0), -1).reshape(-1, 2)
    c = voronoi_cells(g, Region.from_preset("square"))
    np.testing.assert_allclose(areas(c), 4.0, rtol=1e-12)
    assert len(c.neighbours) == 2 * 5 * 4          # only edge-sharing pairs, no diagonal ones


def test_multipart_cell_in_notch():
    # a generator below the notch gap, far from the others, owns parts of both prongs
    notch = Region.from_preset("notch")
    p = np.array([[5.0, 4.0], [1.0, 1.0], [9.0, 1.0]])
    c = voronoi_cells(p, notch)
    assert areas(c).sum() == pytest.approx(notch.area, rel=1e-13)
    geo = c.geometries()
    np.testing.assert_allclose([g.area for g in geo], areas(c), atol=1e-11)


def test_ridge_collinear_with_region_edge():
    # (2, 4) and (3, 4): their bisector x = 2.5 runs along the L-obstacle's edge x = 2.5
    lob = Region.from_preset("L-obstacle")
    p = np.array([[2.0, 4.0], [3.0, 4.0], [6.0, 8.0], [7.0, 2.0]])
    c = voronoi_cells(p, lob)
    a = areas(c)
    np.testing.assert_allclose(a, [g.area for g in c.geometries()], atol=1e-11)
    assert a.min() >= -1e-12 and a.sum() == pytest.approx(lob.area)


def test_cluster_of_nearly_coincident_points():
    p = np.full((6, 2), 3.0) + np.random.default_rng(0).normal(0, 1e-13, (6, 2))
    p = np.vstack([p, [[8.0, 8.0]]])
    c = voronoi_cells(p, Region.from_preset("square"))
    a = areas(c)
    assert a.min() >= -1e-12 and a.sum() == pytest.approx(100.0)
    assert np.count_nonzero(a[:6] > 0) == 1


def test_fuzz_partition_and_mass():
    from hetcov.density import GaussianMixture, region_cells
    rng = np.random.default_rng(123)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 9))
    regions = REGIONS + [Region.from_vertices(np.c_[5 + 5 * np.cos(ang), 5 + 5 * np.sin(ang)])]
    for it in range(240):
        region = regions[it % len(regions)]
        n = int(rng.integers(1, 30))
        mode = it % 5
        if mode == 0:
            p = rng.uniform(-2, 12, (n, 2))
        elif mode == 1:
            p = np.round(rng.uniform(0, 10, (n, 2)))            # duplicates, grid degeneracy
        elif mode == 2:
            p = np.c_[rng.uniform(0, 10, n), np.full(n, 5.0)]   # collinear
        elif mode == 3:                                       # on boundary vertices / edges
            seg = region.segments[rng.integers(0, len(region.segments), n)]
            p = seg[:, :2] + rng.choice([0.0, 0.5, 1.0], n)[:, None] * (seg[:, 2:] - seg[:, :2])
        else:
            p = rng.uniform(0, 10, (1, 2)) + rng.normal(0, 1e-13, (n, 2))
        K = int(rng.integers(1, 4))
        G = GaussianMixture(rng.uniform(0.5, 1, K), rng.uniform(-1, 11, (K, 2)), sigma=rng.uniform(0.3, 3, K))
        c = voronoi_cells(p, region)
        a = areas(c)
        assert abs(a.sum() - region.area) < 1e-9 * region.area and a.min() > -1e-9, (it, mode)
        m = G.moments(c)
        tot = G.moments(region_cells(region)).mass[0]
        assert abs(m.mass.sum() - tot) < 1e-12 and m.mass.min() > -1e-14, (it, mode)
