import numpy as np
import pytest

from hetcov.errors import ScenarioError
from hetcov.scenario.load import region_and_density
from hetcov.scenario.schema import Density
from hetcov.density import Basis, GaussianMixture, QuadratureDensity, Sum, Uniform, make_density
from hetcov.geometry import quadrature
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.region import Region

SQ = Region.from_preset("square")
NOTCH = Region.from_preset("notch")
CH4 = {"kind": "basis", "sigma": 1.8, "constant": 0.0,
       "centers": [[x, y] for y in (1.667, 5, 8.333) for x in (1.667, 5, 8.333)],
       "weights": [1000, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1000]}


@pytest.mark.parametrize("spec", [
    {}, {"kind": "uniform"},
    {"kind": "gaussian_mixture", "components": [{"weight": 1, "mean": [2, 3], "sigma": 1.0},
                                                {"weight": 2, "mean": [8, 8], "cov": [[2, 0.5], [0.5, 1]]}]},
    CH4, {**CH4, "constant": 0.5},
])
@pytest.mark.parametrize("region", [SQ, NOTCH], ids=["square", "notch"])
def test_normalised_mass_sums_to_one(spec, region):
    d = make_density(Density.parse(spec), region)
    rng = np.random.default_rng(0)
    cells = voronoi_cells(rng.uniform(0, 10, (20, 2)), region)
    m = d.moments(cells)
    assert m.mass.sum() == pytest.approx(1.0, abs=1e-13)
    assert np.all(m.mass >= -1e-16)


def test_values_match_moments_by_quadrature():
    d = make_density(Density.parse(CH4), SQ)
    cells = voronoi_cells(np.random.default_rng(1).uniform(0, 10, (8, 2)), SQ)
    q = quadrature.integrate(d, cells, order=20, refine=2)
    m = d.moments(cells)
    np.testing.assert_allclose(m.mass, q.mass, atol=1e-13)
    np.testing.assert_allclose(m.centroid, q.centroid, atol=1e-10)


def test_basis_features_and_component_moments():
    b = Basis([[2, 2], [7, 5]], 1.5, [3.0, 1.0], constant=0.1)
    q = np.array([[2.0, 2.0], [0.0, 0.0]])
    K = b.features(q)
    assert K[0, 0] == pytest.approx(1 / (2 * np.pi * 1.5 ** 2))
    np.testing.assert_allclose(b(q), K @ [3.0, 1.0] + 0.1)
    cells = voronoi_cells(np.array([[3.0, 3.0], [8.0, 6.0], [1.0, 9.0]]), SQ)
    M, L = b.component_moments(cells)
    assert M.shape == (3, 2) and L.shape == (3, 2, 2)
    for j in range(2):
        ref = quadrature.integrate(lambda x: b.features(x)[:, j], cells, order=20, refine=2)
        np.testing.assert_allclose(M[:, j], ref.mass, atol=1e-13)
        np.testing.assert_allclose(L[:, j], ref.first, atol=1e-12)
    # the full moments are the weighted sum plus the constant's uniform part
    m = b.moments(cells)
    area = Uniform().moments(cells).mass
    np.testing.assert_allclose(m.mass, M @ [3.0, 1.0] + 0.1 * area, rtol=1e-13)


def test_sum_and_scaling_are_linear():
    g = GaussianMixture([1.0], [[4, 4]], sigma=2.0)
    dist = QuadratureDensity(lambda q: SQ.boundary_distance(q), order=10, refine=1)
    s = g + 0.5 * dist
    cells = voronoi_cells(np.random.default_rng(2).uniform(0, 10, (6, 2)), SQ)
    ms, mg, md = s.moments(cells), g.moments(cells), dist.moments(cells)
    np.testing.assert_allclose(ms.first, mg.first + 0.5 * md.first, rtol=1e-13)
    q = np.array([[1.0, 2.0]])
    np.testing.assert_allclose(s(q), g(q) + 0.5 * dist(q))
    assert isinstance(s, Sum)


def test_boundary_distance_quadrature_converges():
    # int over the square of D(q) = 2 * int_0^5 (10 - 2t) * 2 dt... = 4 * int_0^5 t (10 - 2t) dt = 500/3
    dist = QuadratureDensity(lambda q: SQ.boundary_distance(q), order=8, refine=2)
    cells = voronoi_cells(np.array([[2.0, 3.0], [6.0, 7.0], [8.0, 2.0]]), SQ)
    assert dist.moments(cells).mass.sum() == pytest.approx(500 / 3, rel=1e-3)


@pytest.mark.parametrize("spec, field", [
    ({"kind": "lognormal"}, "density.kind"),
    ({"kind": "uniform", "sigma": 1}, "density.sigma"),
    ({"kind": "gaussian_mixture"}, "density.components"),
    ({"kind": "gaussian_mixture", "components": [{"mean": [1, 1], "sigma": -1}]}, "density.components.0.sigma"),
    ({"kind": "gaussian_mixture", "components": [{"mean": [1, 1], "sigma": 1}, {"mean": [1], "sigma": 1}]},
     "density.components.1.mean"),
    ({"kind": "gaussian_mixture", "components": [{"mean": [1, 1], "cov": [[1, 2], [2, 1]]}]},
     "density.components.0.cov"),
    ({"kind": "gaussian_mixture", "components": [{"mean": [1, 1]}]}, "density.components.0"),
    ({"kind": "basis", "centers": [[1, 1]], "sigma": 0, "weights": [1]}, "density.sigma"),
    ({"kind": "basis", "centers": [[1, 1]], "sigma": 1, "weights": [1, 2]}, "density.weights"),
    ({"kind": "gaussian_mixture", "components": [{"mean": [1e3, 1e3], "sigma": 1}]}, "density"),
    ({"normalise": "yes"}, "density.normalise"),
])
def test_bad_specs_name_the_field(spec, field):
    with pytest.raises(ScenarioError) as err:
        region_and_density({"density": spec}, "f.yaml")
    assert err.value.field == field
    assert str(err.value).startswith(f"f.yaml: {field}:")
