import numpy as np
import pytest

from hetcov.scenario.schema import Density
from hetcov.control.outer import outer_step
from hetcov.density import GaussianMixture, Uniform, make_density
from hetcov.geometry import quadrature
from hetcov.geometry.region import Region

SQ = Region.from_preset("square")


def test_quadrant_centroids_and_costs():
    p = np.array([[2.5, 2.5], [7.5, 2.5], [2.5, 7.5], [7.5, 7.5]]) + 0.5
    st = outer_step(p, SQ, Uniform().normalised(SQ))
    # cells are the quadrants... of the shifted grid: split lines at x = y = 5.5
    np.testing.assert_allclose(st.mass.sum(), 1.0, rtol=1e-14)
    np.testing.assert_allclose(st.centroid[0], [2.75, 2.75], rtol=1e-14)
    # H_centroid: 1/2 sum int |q - C|^2 phi, rectangle a x b: (a^2 + b^2)/12 * area
    sides = [(5.5, 5.5), (4.5, 5.5), (5.5, 4.5), (4.5, 4.5)]
    hc = 0.5 * sum((a * a + b * b) / 12 * a * b for a, b in sides) / 100
    assert st.H_centroid == pytest.approx(hc, rel=1e-13)
    h = hc + 0.5 * sum(st.mass[i] * np.sum((p[i] - st.centroid[i]) ** 2) for i in range(4))
    assert st.H == pytest.approx(h, rel=1e-13)


@pytest.mark.parametrize("name", ["square", "notch", "L-obstacle"])
def test_costs_against_quadrature_and_H_ge_Hc(name):
    region = Region.from_preset(name)
    dens = GaussianMixture([1.0, 0.5], [[3, 3], [7, 2]], sigma=[1.5, 2.0]).normalised(region)
    rng = np.random.default_rng(4)
    p = rng.uniform(0, 10, (15, 2))
    st = outer_step(p, region, dens)
    assert st.H >= st.H_centroid
    cells = st.cells
    # H by quadrature of |q - p_owner|^2 phi, cell by cell
    h = 0.0
    for i in range(len(p)):
        q = quadrature.integrate(lambda x, i=i: dens(x) * np.sum((x - p[i]) ** 2, axis=1), cells,
                                 order=16, refine=1)
        h += 0.5 * q.mass[i]
    assert st.H == pytest.approx(h, rel=1e-10)


def test_empty_cell_keeps_position():
    lob = Region.from_preset("L-obstacle")
    p = np.array([[1.0, 7.0], [6.0, 6.0], [5.0, 2.0], [-20.0, 5.0]])
    st = outer_step(p, lob, Uniform().normalised(lob))
    np.testing.assert_array_equal(st.centroid[3], p[3])
    assert st.mass[3] == 0


@pytest.mark.parametrize("spec", [{}, {"kind": "gaussian_mixture", "components": [
    {"weight": 1, "mean": [2, 3], "sigma": 1.2}, {"weight": 1, "mean": [8, 7], "cov": [[2, 0.5], [0.5, 1]]}]}])
@pytest.mark.parametrize("name", ["square", "notch"])
def test_lloyd_decreases_H_centroid_monotonically(spec, name):
    region = Region.from_preset(name)
    dens = make_density(Density.parse(spec), region)
    rng = np.random.default_rng(7)
    p = rng.uniform(0, 10, (15, 2))
    p = p[region.contains(p)]
    prev = np.inf
    for _ in range(40):
        st = outer_step(p, region, dens)
        assert st.H_centroid <= prev * (1 + 1e-12)
        assert st.H_centroid <= st.H * (1 + 1e-12)
        prev = st.H_centroid
        p = st.centroid
