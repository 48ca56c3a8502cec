"""Inputs that used to hang or blow up: an impossible placement fails at once saying how many fit, a
large feasible one is fast and exact, and YAML alias bombs, recursive aliases and deep nesting are
refused in little time and memory."""

import time
import tracemalloc

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

from hetcov.errors import ScenarioError
from hetcov.scenario import load_scenario
from hetcov.scenario.placement import packing_bound, random_positions

SQUARE = shapely.box(0, 0, 10, 10)


def min_distance(points):
    d, _ = cKDTree(points).query(points, k=2)
    return d[:, 1].min()


def test_an_impossible_placement_fails_at_once_saying_how_many_fit(tmp_path):
    path = tmp_path / "crowd.yaml"
    path.write_text("agents: [{kind: unicycle, count: 100000}]\n")
    start = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert time.perf_counter() - start < 1.0
    assert info.value.field == "agents.0.placement.random"
    assert "cannot place 100000 agents 0.3 apart: at most 1361 fit" in info.value.message


def test_the_packing_bound_is_an_upper_bound_and_not_far_off():
    # a hexagonal packing with spacing s fits about area / (sqrt(3)/2 s^2) points: the bound is above
    s = 0.5
    rows = [(x + (j % 2) * s / 2, j * s * np.sqrt(3) / 2) for j in range(int(10 / (s * np.sqrt(3) / 2)) + 1)
            for x in np.arange(0, 10 + 1e-9, s)]
    hexagonal = np.array([p for p in rows if p[0] <= 10 and p[1] <= 10])
    assert min_distance(hexagonal) == pytest.approx(s)
    assert len(hexagonal) <= packing_bound(SQUARE, s) <= 1.3 * len(hexagonal)
    assert packing_bound(SQUARE, 0.0) == np.inf and packing_bound(SQUARE, 1.0, margin=6) == 0


def test_a_large_feasible_placement_is_fast_spaced_and_seeded():
    start = time.perf_counter()
    result = random_positions(SQUARE, 2000, seed=4, min_spacing=0.1)
    assert time.perf_counter() - start < 1.0
    assert result.complete and result.points.shape == (2000, 2)
    assert min_distance(result.points) >= 0.1
    assert shapely.contains_xy(SQUARE, *result.points.T).all()
    again = random_positions(SQUARE, 2000, seed=4, min_spacing=0.1)
    assert np.array_equal(again.points, result.points)
    assert not np.array_equal(random_positions(SQUARE, 2000, seed=5, min_spacing=0.1).points, result.points)


def test_placement_keeps_margin_and_taken_places_and_saturates():
    taken = np.array([[5.0, 5.0], [5.05, 5.0]])          # explicit starts may be closer than the spacing
    result = random_positions(SQUARE, 300, seed=1, min_spacing=0.4, margin=0.5, taken=taken)
    assert result.complete
    d_taken, _ = cKDTree(taken).query(result.points)
    assert d_taken.min() >= 0.4 and min_distance(result.points) >= 0.4
    assert (result.points >= 0.5).all() and (result.points <= 9.5).all()
    start = time.perf_counter()
    full = random_positions(SQUARE, 1000, seed=0, min_spacing=0.3)      # below the bound, above jamming
    assert time.perf_counter() - start < 3.0
    assert not full.complete and 700 < len(full.points) < 900 and min_distance(full.points) >= 0.3


BOMB = "[" + ", ".join(['&a0 [1,2,3,4,5,6,7,8,9]']
                       + [f'&a{i} [' + ','.join([f'*a{i - 1}'] * 9) + ']' for i in range(1, 10)]) + "]"


@pytest.mark.parametrize("where", ["name: BOMB\nagents: [{kind: unicycle, count: 2}]\n",
                                   "agents: [{kind: unicycle, count: 2, headings: BOMB}]\n",
                                   "agents: [{kind: unicycle, count: 2, mapping: {set: {x: BOMB}}}]\n",
                                   "adaptive: {a_hat0: BOMB}\nagents: [{kind: unicycle, count: 2}]\n"])
def test_an_alias_bomb_is_refused_in_little_time_and_memory(tmp_path, where):
    path = tmp_path / "bomb.yaml"
    path.write_text(where.replace("BOMB", BOMB))
    assert path.stat().st_size < 2000                       # 9^10 values, written in under 2 KB
    tracemalloc.start()
    start = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert seconds < 0.5 and peak < 20e6
    assert "more than 1000000 values once its aliases are expanded" in info.value.message


def test_recursion_and_depth_are_refused_and_ordinary_aliases_work(tmp_path):
    path = tmp_path / "s.yaml"
    for text, message in [("name: &a [*a]\n", "recursive structure"),
                          ("name: " + "[" * 1200 + "]" * 1200 + "\n", "nested more than 40 levels"),
                          ("x: &m {a: *m}\n", "recursive node")]:        # PyYAML refuses it itself
        path.write_text(text + "agents: [{kind: unicycle, count: 2}]\n")
        with pytest.raises(ScenarioError, match=message):
            load_scenario(path)
    path.write_text("agents:\n  - &group {kind: single_integrator, count: 2, gains: {k: 4}}\n  - *group\n")
    s = load_scenario(path)
    assert len(s.agents) == 4 and all(a.parameters["k"] == 4.0 for a in s.agents)
