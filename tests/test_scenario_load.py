"""Scenario loading: overrides, seeded placement, the built agents, the resolved round trip,
the thesis configs, and the CLI's one-line error."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
import yaml

from hetcov.errors import ScenarioError
from hetcov.scenario import load_scenario
from hetcov.contracts import GAIN_DEFAULTS

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "configs" / "thesis"


def write(tmp_path, data, name="scn.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


RANDOM = {"agents": [{"kind": "single_integrator", "count": 6, "placement": {"random": {"seed": 7}}},
                     {"kind": "double_integrator", "count": 4,
                      "placement": {"random": {"seed": 8, "min_spacing": 1.0, "margin": 0.5}}}],
          "region": {"preset": "notch"}}


def test_overrides_change_values_and_lists(tmp_path):
    path = THESIS / "ch3_uniform_random.yaml"
    s = load_scenario(path, ["timing.stop_time=7.5", "agents.1.gains.k1=4", "control.mass_input=cell",
                             "agents.0.positions.0=[5, 5]", "name=other"])
    assert s.timing.stop_time == 7.5 and s.control.mass_input == "cell" and s.name == "other"
    assert s.agents[5].parameters["k1"] == 4.0 and s.agents[6].parameters["k1"] == 4.0
    assert s.initial_poses[0, :2].tolist() == [5.0, 5.0]
    assert s.output_dir == Path.cwd() / "runs/other"     # relative to the current directory, recorded absolute


@pytest.mark.parametrize("text, field", [
    ("timing.stop_time", "--set timing.stop_time"),
    ("=3", "--set =3"),
    ("agents.9.count=3", "--set agents.9"),
    ("agents.x.count=3", "--set agents.x"),
    ("name.first=3", "--set name.first"),
    ("timing.stop_time=[1", "--set timing.stop_time"),
])
def test_bad_overrides(text, field):
    with pytest.raises(ScenarioError) as info:
        load_scenario(THESIS / "ch3_uniform_random.yaml", [text])
    assert info.value.field == field


def test_override_is_validated():
    with pytest.raises(ScenarioError) as info:
        load_scenario(THESIS / "ch3_uniform_random.yaml", ["timing.comm_step=-1"])
    assert info.value.field == "timing.comm_step"


def test_random_placement_seeded_inside_and_spaced(tmp_path):
    s1 = load_scenario(write(tmp_path, RANDOM))
    s2 = load_scenario(write(tmp_path, RANDOM))
    assert np.array_equal(s1.initial_poses, s2.initial_poses)
    pts = s1.initial_poses[:, :2]
    poly = s1.region.polygon
    assert shapely.contains_xy(poly, pts[:, 0], pts[:, 1]).all()
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts)) * 99
    assert d.min() >= 0.3 and d[6:, :].min() >= 1.0
    assert (shapely.distance(poly.exterior, shapely.points(pts[6:])) >= 0.5).all()
    other = yaml.safe_load(yaml.safe_dump(RANDOM))
    other["agents"][0]["placement"]["random"]["seed"] = 70
    s3 = load_scenario(write(tmp_path, other))
    assert not np.allclose(s3.initial_poses[:6], s1.initial_poses[:6])


def test_random_placement_impossible(tmp_path):
    data = {"agents": [{"kind": "unicycle", "count": 50, "placement": {"random": {"min_spacing": 3}}}]}
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, data))
    assert info.value.field == "agents.0.placement.random"


def test_random_placement_avoids_explicit_positions(tmp_path):
    data = {"agents": [{"kind": "unicycle", "positions": [[5, 5]]},
                       {"kind": "single_integrator", "count": 30, "placement": {"random": {"min_spacing": 1.2}}}]}
    s = load_scenario(write(tmp_path, data))
    assert np.linalg.norm(s.initial_poses[1:, :2] - [5, 5], axis=1).min() >= 1.2


def test_agent_specs_parameters():
    s = load_scenario(THESIS / "ch3_uniform_random.yaml")
    kinds = [a.kind for a in s.agents]
    assert kinds == ["single_integrator"] * 5 + ["double_integrator"] * 5 + ["unicycle"] * 5
    assert [a.id for a in s.agents] == list(range(15)) and [a.group for a in s.agents][::5] == [0, 1, 2]
    single, double, uni = s.agents[0], s.agents[5], s.agents[10]
    assert single.parameters == {"k": 6.0, "x0": 0.3, "y0": 8.6, "heading0": 0.0, "solver_step": 0.01}
    assert double.parameters == {"k1": 3.0, "k2": 2.0, "x0": 4.2, "y0": 7.2, "heading0": 0.0,
                                 "vx0": 0.0, "vy0": 0.0, "solver_step": 0.01}
    assert uni.parameters["controller"] == 0 and uni.parameters["omega_max"] == pytest.approx(np.pi)
    assert {k: uni.parameters[k] for k in ("k3", "gamma", "h", "v_max")} == \
        {k: GAIN_DEFAULTS[k] for k in ("k3", "gamma", "h", "v_max")}
    assert s.initial_poses.shape == (15, 5)
    proj = load_scenario(THESIS / "ch3_uniform_random.yaml", ["agents.2.controller=projection"])
    assert proj.agents[10].parameters["controller"] == 1


@pytest.mark.parametrize("name", sorted(p.stem for p in THESIS.glob("*.yaml")))
def test_agent_models_switch_gives_the_simulink_unicycle(name):
    """One switch turns every thesis config's unicycles into the thesis' Simulink model: the chart's
    law, |v| <= wheel radius 0.1 m x wheel speed pi rad/s, no turn-rate limit; the rest is unchanged."""
    from hetcov.contracts import CONTROLLERS
    eq = load_scenario(THESIS / f"{name}.yaml")
    sim = load_scenario(THESIS / f"{name}.yaml", ["control.agent_models=simulink"])
    assert eq.control.agent_models == "equations"
    for a, b in zip(eq.agents, sim.agents):
        if a.kind == "unicycle":
            assert a.parameters["controller"] == CONTROLLERS["polar"]
            assert a.parameters["omega_max"] == pytest.approx(np.pi) and a.parameters["v_max"] == 0.0
            assert b.parameters["controller"] == CONTROLLERS["simulink"] == 2
            assert b.parameters["omega_max"] == 0.0 and b.parameters["v_max"] == pytest.approx(0.1 * np.pi)
            assert {k: v for k, v in a.parameters.items() if k not in ("controller", "omega_max", "v_max")} \
                == {k: v for k, v in b.parameters.items() if k not in ("controller", "omega_max", "v_max")}
        else:
            assert a.parameters == b.parameters


def test_agent_models_explicit_group_values_win(tmp_path):
    path = THESIS / "ch3_uniform_random.yaml"
    s = load_scenario(path, ["control.agent_models=simulink", "agents.2.controller=polar",
                             "agents.2.gains.v_max=0.5"])
    uni = s.agents[10].parameters
    assert uni["controller"] == 0 and uni["v_max"] == 0.5 and uni["omega_max"] == 0.0
    assert load_scenario(path, ["agents.2.gains.omega_max=0"]).agents[10].parameters["omega_max"] == 0.0


def test_resolved_round_trip(tmp_path):
    s = load_scenario(write(tmp_path, RANDOM))
    again = tmp_path / "resolved.yaml"
    again.write_text(yaml.safe_dump(s.resolved, sort_keys=False))
    r = load_scenario(again)
    assert np.array_equal(r.initial_poses, s.initial_poses)
    assert r.resolved == {**s.resolved, "name": s.resolved["name"]}
    assert r.timing == s.timing and r.control == s.control


def _boundary_distance(p):
    return np.minimum.reduce([p[:, 0], p[:, 1], 10 - p[:, 0], 10 - p[:, 1]])


def test_thesis_configs():
    i = np.arange(1, 16)
    unit = np.column_stack([0.1 * (i % 4), 0.1 * np.floor(i / np.sqrt(15))])
    for name in ("ch3_uniform_random", "ch3_uniform_unit_A", "ch3_uniform_unit_B",
                 "ch3_bimodal_random", "ch3_bimodal_unit"):
        s = load_scenario(THESIS / f"{name}.yaml")
        assert s.name == name and len(s.agents) == 15
        assert [a.kind for a in s.agents][::5] == ["single_integrator", "double_integrator", "unicycle"]
        p = s.initial_poses[:, :2]
        if "unit" in name:
            assert sorted(map(tuple, p.round(9))) == sorted(map(tuple, unit.round(9)))
        dens = s.resolved["density"]
        assert dens["kind"] == ("uniform" if "uniform" in name else "basis")
    a = load_scenario(THESIS / "ch3_uniform_unit_A.yaml").initial_poses[:, :2]
    b = load_scenario(THESIS / "ch3_uniform_unit_B.yaml").initial_poses[:, :2]
    da, db = _boundary_distance(a), _boundary_distance(b)
    assert da[10:].max() <= np.sort(da)[4] + 1e-12      # A: unicycles on the 5 nearest points
    assert db[10:].min() >= np.sort(db)[-5] - 1e-12     # B: unicycles on the 5 farthest points
    assert da[10:].max() == 0 and db[10:].min() == pytest.approx(0.1)


def test_cli_bad_scenario_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("agents:\n  - kind: single_integrator\n    count: 3\n    positions: [[1, 1], [2, 2]]\n")
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "run", str(bad)], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(bad) in lines[0] and "agents.0.positions" in lines[0] and "Traceback" not in proc.stderr


def test_reference_page_is_current():
    from hetcov.scenario.schema import reference_page
    assert (ROOT / "docs" / "scenario.md").read_text() == reference_page(), \
        "regenerate: python -c 'from hetcov.scenario.schema import reference_page as r; " \
        "open(\"docs/scenario.md\", \"w\").write(r())'"
