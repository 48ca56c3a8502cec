"""Reproducing the thesis' Chapter 3 costs: the discrete grid Lloyd iteration of its MATLAB script
(hetcov.reproduce.thesis_grid) gives the thesis' numbers; the thesis-grid controller run through the
master and the `hetcov reproduce` command agree with it."""

import json
from pathlib import Path

import numpy as np
import pytest

from hetcov.control import grid
from hetcov.cosim import master
from hetcov.density import make_density
from hetcov.geometry.region import Region
from hetcov.reproduce import thesis_grid as tg
from hetcov.scenario import load_scenario
from hetcov.scenario.schema import Density

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("case", tg.CASES, ids=[c.name for c in tg.CASES])
def test_thesis_numbers(case):
    r = tg.run_case(case)
    assert r.converged
    assert abs(r.initial - case.initial) <= 0.01 * case.initial
    assert abs(r.final - case.final) <= 0.005 * case.final
    assert np.all(np.diff(r.costs) <= 1e-12)          # Lloyd never raises the centroid cost


def test_conventions():
    nodes = grid.grid_nodes()
    assert nodes.shape == (10201, 2) and nodes.min() == 0 and np.isclose(nodes.max(), 10)
    u = tg.unit_square_start()
    assert u[0].tolist() == [0.1, 0.0] and np.allclose(u[3], [0.0, 0.1]) and np.allclose(u[14], [0.3, 0.3])
    big = tg.BASIS_CENTERS[tg.BASIS_A == 1000]
    assert np.allclose(big, [[10 / 6, 10 / 6], [50 / 6, 50 / 6]]) and (tg.BASIS_A == 0.1).sum() == 7
    for kind in ("uniform", "bimodal"):
        assert tg.thesis_masses(kind, nodes).sum() == pytest.approx(1.0, abs=1e-12)


def test_partition_against_naive_loop():
    rng = np.random.default_rng(3)
    nodes = grid.grid_nodes((0, 0, 2, 1), 0.1)
    masses = rng.uniform(0.5, 1.5, len(nodes))
    masses /= masses.sum()
    points = rng.uniform((0, 0), (2, 1), (4, 2))
    part = grid.partition(points, nodes, masses)
    mass, first, H = np.zeros(4), np.zeros((4, 2)), 0.0
    owner = []
    for q, m in zip(nodes, masses):
        i = min(range(4), key=lambda j: (q - points[j]) @ (q - points[j]))
        owner.append(i)
        mass[i] += m
        first[i] += m * q
        H += 0.5 * m * (q - points[i]) @ (q - points[i])
    cent = first / mass[:, None]
    Hc = sum(0.5 * m * (q - cent[i]) @ (q - cent[i]) for q, m, i in zip(nodes, masses, owner))
    assert part.labels.tolist() == owner
    assert np.allclose(part.mass, mass) and np.allclose(part.centroid, cent)
    assert part.H == pytest.approx(H, rel=1e-12) and part.H_centroid == pytest.approx(Hc, rel=1e-12)
    assert part.H_centroid <= part.H


def test_two_agents_closed_form():
    # uniform grid on [0,10]^2, agents symmetric about x = 5; ties at x = 5 go to agent 0
    nodes = grid.grid_nodes()
    masses = np.full(len(nodes), 1 / len(nodes))
    part = grid.partition([[2.5, 5.0], [7.5, 5.0]], nodes, masses)
    assert part.mass[0] == pytest.approx(51 / 101) and part.mass[1] == pytest.approx(50 / 101)
    assert part.centroid[0] == pytest.approx([2.5, 5.0]) and part.centroid[1] == pytest.approx([7.55, 5.0])


@pytest.mark.slow
def test_grid_controller_through_master_matches_thesis_grid():
    for case in (tg.CASES[0], tg.CASES[3]):
        s = load_scenario(ROOT / "configs" / "thesis" / f"{case.scenario}.yaml",
                          ["control.integration=thesis-grid", "control.move=jump", "timing.stop_time=20",
                           "timing.tolerance=0"])
        summary = master.run(s, out_dir=None, progress=False)
        ref = tg.run_case(case)
        assert summary["status"] == "completed"            # tolerance 0: on to stop_time, past the fixed point
        assert summary["cost_centroid_initial"] == pytest.approx(ref.initial, rel=1e-9)
        assert summary["cost_centroid_final"] == pytest.approx(ref.final, rel=1e-9)


def test_reproduce_cli_json(tmp_path, capsys):
    from hetcov.cli import main
    out = tmp_path / "r.json"
    assert main(["reproduce", "--no-exact", "--chapters", "3", "--json", str(out)]) == 0
    stdout = capsys.readouterr().out
    rows = json.loads(out.read_text())
    assert [r["case"] for r in rows] == [c.name for c in tg.CASES]
    for r, c in zip(rows, tg.CASES):
        assert r["chapter"] == 3 and set(r) >= {"thesis", "faithful", "exact", "exact_simulink"}
        assert r["thesis"] == {"initial": c.initial, "final": c.final}
        assert abs(r["faithful"]["final"] - c.final) <= 0.005 * c.final
        assert r["exact"] is None and r["exact_simulink"] is None
        assert c.name in stdout
    assert "Chapter 3" in stdout and "Chapter 4" not in stdout


@pytest.mark.slow
def test_reproduce_prints_chapters_3_4_5_side_by_side(tmp_path, capsys):
    """Every chapter, every column, on shortened copies of the thesis scenarios: the thesis, the
    thesis code's reproduction, the exact co-simulation with the equations' and the Simulink unicycles;
    --json carries the same rows."""
    import yaml

    from hetcov.cli import main
    from hetcov.reproduce import thesis_adaptive, thesis_nonconvex
    configs = tmp_path / "configs"
    configs.mkdir()
    for path in (ROOT / "configs" / "thesis").glob("*.yaml"):
        data = yaml.safe_load(path.read_text())
        data["timing"]["stop_time"] = 20.0 if path.stem.startswith("ch4") else 2.0
        (configs / path.name).write_text(yaml.safe_dump(data))
    out = tmp_path / "r.json"
    assert main(["reproduce", "--configs", str(configs), "--json", str(out)]) == 0
    stdout = capsys.readouterr().out
    rows = json.loads(out.read_text())
    assert [(r["chapter"], r["case"]) for r in rows] == \
        [(3, c.name) for c in tg.CASES] + [(4, c.name) for c in thesis_adaptive.CASES] + \
        [(5, c.name) for c in thesis_nonconvex.CASES]
    for r in rows:
        assert r["faithful"] is not None and r["exact"] is not None and r["exact_simulink"] is not None
        assert r["exact"]["status"] in ("completed", "converged")
        assert r["case"] in stdout
    for chapter in ("Chapter 3", "Chapter 4", "Chapter 5"):
        assert chapter in stdout
    ch4 = [r for r in rows if r["chapter"] == 4]
    for r, case in zip(ch4, thesis_adaptive.CASES):
        assert abs(r["faithful"]["reduction"] - case.reduction) < 1.0
        assert f"{r['faithful']['reduction']:.2f}%" in stdout
    ch5 = {r["case"]: r for r in rows if r["chapter"] == 5}
    assert ch5["heuristic"]["thesis"]["time_outside"] == 0.0
    # the thesis' own code, with its Simulink paths, lets agents leave under the heuristic too
    assert ch5["plain"]["faithful"]["time_outside"] > ch5["heuristic"]["faithful"]["time_outside"] > 0
    assert f"{ch5['heuristic']['faithful']['time_outside']:.4g} s" in stdout


@pytest.mark.slow
def test_exact_cosimulation_beats_thesis():
    from hetcov.commands.reproduce import cosimulate
    for case in (tg.CASES[0], tg.CASES[2]):
        summary = cosimulate(ROOT / "configs" / "thesis" / f"{case.scenario}.yaml")
        assert summary["status"] == "converged", summary["reason"]
        assert summary["cost_centroid_final"] < case.final


def test_grid_controller_region_nodes_and_lost_agents():
    region = Region.from_preset("notch")
    density = make_density(Density.parse({"kind": "uniform", "normalise": True}), region)
    ctl = grid.GridController(region, density, spacing=0.1)
    assert np.asarray(region.contains(ctl.nodes)).all()
    # the notch removes (10/3, 20/3) x (5, 10]: 33 columns x 50 rows of the 101 x 101 nodes
    assert len(ctl.nodes) == 10201 - 33 * 50 and ctl.masses.sum() == pytest.approx(1.0)
    poses = np.zeros((4, 5))
    poses[:, :2] = [[1, 1], [9, 9], [5, 2], [1, 9]]
    alive = np.array([True, True, False, True])
    d = ctl.step(0.0, poses, alive)
    ref = grid.partition(poses[alive, :2], ctl.nodes, ctl.masses)
    assert np.allclose(d.centroids[alive], ref.centroid) and np.isnan(d.centroids[2]).all()
    assert d.masses[2] == 0 and d.masses.sum() == pytest.approx(1.0)
    assert np.allclose(d.setpoints[2], [5, 2]) and d.H == pytest.approx(ref.H)
    assert d.H_centroid < d.H and d.cells is None


@pytest.mark.slow
def test_grid_heuristic_and_guard_are_the_thesis_codes():
    """thesis-grid with the heuristic: the code's M1 = M + d exp(-0.5 k) bwdist(obstacles) (pixels)
    at iteration k = 1, centroids as node sums, and no move to a centroid outside Q."""
    from hetcov.control.heuristic import thesis_code_strength
    region = Region.from_preset("notch")
    density = make_density(Density.parse({"kind": "uniform", "normalise": True}), region)
    all_nodes = grid.grid_nodes()
    valid = np.asarray(region.contains(all_nodes), bool)
    border = (all_nodes.min(1) < 1e-9) | (all_nodes.max(1) > 10 - 1e-9)
    obst = all_nodes[~valid | border] / 0.1
    px = np.rint(all_nodes[valid] / 0.1)
    D_px = np.sqrt(((px[:, None, :] - obst[None]) ** 2).sum(-1)).min(1)       # bwdist, brute force
    ctl = grid.GridController(region, density, 0.1,
                              heuristic=(thesis_code_strength(2.0, region, density), 0.5, "iterations"))
    assert np.allclose(ctl.nodes, all_nodes[valid]) and np.allclose(ctl.D, 0.1 * D_px, atol=1e-12)
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 10, (40, 2))
    pts = pts[region.contains(pts)][:12]
    poses = np.zeros((12, 5))
    poses[:, :2] = pts
    dec = ctl.step(0.0, poses, np.ones(12, bool))
    M = np.full(len(px), 1.0 / len(px))
    M1 = M + 2.0 * np.exp(-0.5 * 1) * D_px
    labels = grid.partition(pts, ctl.nodes, ctl.masses).labels
    goal = np.array([[np.sum(M1[labels == i] * ctl.nodes[labels == i, k]) / M1[labels == i].sum()
                      for k in (0, 1)] for i in range(12)])
    inside = np.asarray(region.contains(goal), bool)
    assert np.allclose(dec.setpoints[inside], goal[inside], atol=1e-12)
    assert np.allclose(dec.setpoints[~inside], pts[~inside])
    assert dec.extras["heuristic_weight"] == pytest.approx(thesis_code_strength(2.0, region, density)
                                                           * np.exp(-0.5))
    # the guard: the cell of an agent just below the notch wraps round it; its centroid is in the notch
    plain = grid.GridController(region, density, 0.1)
    two = np.zeros((2, 5))
    two[:, :2] = [[5.0, 4.9], [5.0, 0.5]]
    d = plain.step(0.0, two, np.ones(2, bool))
    assert not region.contains(d.centroids[:1])[0] and np.allclose(d.setpoints[0], [5.0, 4.9])
    assert np.allclose(d.setpoints[1], d.centroids[1])
