"""Every bad scenario input is one ScenarioError naming the file and the field."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from hetcov.errors import ScenarioError
from hetcov.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]

BASE = {
    "agents": [
        {"kind": "single_integrator", "positions": [[1, 1], [2, 2]]},
        {"kind": "unicycle", "positions": [[8, 8]], "headings": [0.5]},
    ],
}


def write(tmp_path, data, name="scn.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def with_(**sections):
    data = yaml.safe_load(yaml.safe_dump(BASE))
    data.update(sections)
    return data


def error(tmp_path, data, overrides=()):
    path = write(tmp_path, data)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    exc = info.value
    assert exc.file == str(path)
    assert "\n" not in str(exc)
    return exc


def test_base_loads(tmp_path):
    s = load_scenario(write(tmp_path, BASE))
    assert s.name == "scn" and len(s.agents) == 3
    assert np.allclose(s.initial_poses, [[1, 1, 0, 0, 0], [2, 2, 0, 0, 0], [8, 8, 0.5, 0, 0]])


def test_unknown_top_key_suggests(tmp_path):
    exc = error(tmp_path, with_(timming={"comm_step": 0.1}))
    assert exc.field == "timming" and "did you mean 'timing'" in exc.message


def test_unknown_nested_key_suggests(tmp_path):
    exc = error(tmp_path, with_(timing={"comm_stp": 0.1}))
    assert exc.field == "timing.comm_stp" and "did you mean 'comm_step'" in exc.message


def test_unknown_agent_key(tmp_path):
    data = with_()
    data["agents"][1]["heading"] = [0.0]
    exc = error(tmp_path, data)
    assert exc.field == "agents.1.heading" and "'headings'" in exc.message


def test_bad_choice_suggests(tmp_path):
    data = with_()
    data["agents"][1]["kind"] = "unicycel"
    exc = error(tmp_path, data)
    assert exc.field == "agents.1.kind" and "did you mean 'unicycle'" in exc.message


@pytest.mark.parametrize("value", ["long", True, [1]])
def test_wrong_type(tmp_path, value):
    exc = error(tmp_path, with_(timing={"stop_time": value}))
    assert exc.field == "timing.stop_time" and "expected a number" in exc.message


def test_null_means_not_given(tmp_path):
    """An explicit null for an optional key, a section or a mapping is its default; for a
    required key it is an error."""
    default = load_scenario(write(tmp_path, BASE, "default.yaml"))
    nulls = with_(timing=None, region=None, density=None, control=None, transport=None, output=None,
                  adaptive=None, nonconvex=None, name=None)
    nulls["agents"][0]["gains"] = None
    nulls["agents"][1]["controller"] = None
    s = load_scenario(write(tmp_path, nulls, "default.yaml"))
    assert s.resolved == default.resolved
    assert load_scenario(write(tmp_path, with_(timing={"stop_time": None}))).timing.stop_time == 60.0
    exc = error(tmp_path, {"agents": None})
    assert exc.field == "agents" and exc.message == "is required, got null"
    exc = error(tmp_path, with_(density={"kind": "gaussian_mixture", "components": [{"mean": None, "sigma": 1}]}))
    assert exc.field == "density.components.0.mean" and "required" in exc.message


@pytest.mark.parametrize("key", ["comm_step", "outer_period", "stop_time", "solver_step", "rest_tolerance"])
@pytest.mark.parametrize("value", [0, -0.05])
def test_non_positive_step(tmp_path, key, value):
    exc = error(tmp_path, with_(timing={key: value}))
    assert exc.field == f"timing.{key}" and "positive" in exc.message


def test_tolerance_zero_runs_to_stop_time(tmp_path):
    assert load_scenario(write(tmp_path, with_(timing={"tolerance": 0}))).timing.tolerance == 0
    exc = error(tmp_path, with_(timing={"tolerance": -1e-3}))
    assert exc.field == "timing.tolerance" and "non-negative" in exc.message


def test_outer_period_not_multiple(tmp_path):
    exc = error(tmp_path, with_(timing={"comm_step": 0.05, "outer_period": 0.07}))
    assert exc.field == "timing.outer_period" and "multiple" in exc.message
    exc = error(tmp_path, with_(timing={"comm_step": 0.05, "outer_period": 0.025}))
    assert exc.field == "timing.outer_period"


def test_outer_period_multiple_is_float_tolerant(tmp_path):
    # 0.15 / 0.05 = 2.9999999999999996 in binary floating point
    s = load_scenario(write(tmp_path, with_(timing={"comm_step": 0.05, "outer_period": 0.15})))
    assert s.timing.outer_period == 0.15


def test_solver_step_not_dividing_warns(tmp_path, capsys):
    s = load_scenario(write(tmp_path, with_(timing={"comm_step": 0.05, "solver_step": 0.03})))
    assert len(s.warnings) == 1 and "timing.solver_step" in s.warnings[0]
    assert capsys.readouterr().err == ""          # the library does not print; `hetcov run` does
    s = load_scenario(write(tmp_path, with_(timing={"comm_step": 0.05, "solver_step": 0.01})))
    assert s.warnings == ()


def test_agent_outside_region(tmp_path):
    data = with_()
    data["agents"][0]["positions"][1] = [10.5, 3]
    exc = error(tmp_path, data)
    assert exc.field == "agents.0.positions.1" and "outside the region" in exc.message


def test_agent_on_boundary_is_inside(tmp_path):
    data = with_()
    data["agents"][0]["positions"] = [[0.0, 0.0], [10.0, 3.0]]
    assert len(load_scenario(write(tmp_path, data)).agents) == 3


def test_agent_inside_hole_is_outside(tmp_path):
    region = {"exterior": [[0, 0], [10, 0], [10, 10], [0, 10]], "holes": [[[4, 4], [6, 4], [6, 6], [4, 6]]]}
    data = with_(region=region)
    data["agents"][0]["positions"][0] = [5, 5]
    exc = error(tmp_path, data)
    assert exc.field == "agents.0.positions.0"


def test_self_intersecting_polygon(tmp_path):
    exc = error(tmp_path, with_(region={"exterior": [[0, 0], [10, 10], [10, 0], [0, 10]]}))
    assert exc.field == "region.exterior" and "self-intersection at (5, 5)" in exc.message


def test_hole_outside_exterior(tmp_path):
    region = {"exterior": [[0, 0], [10, 0], [10, 10], [0, 10]], "holes": [[[12, 1], [14, 1], [14, 3]]]}
    exc = error(tmp_path, with_(region=region))
    assert exc.field == "region.holes"


def test_preset_and_exterior(tmp_path):
    exc = error(tmp_path, with_(region={"preset": "square", "exterior": [[0, 0], [1, 0], [0, 1]]}))
    assert exc.field == "region"
    exc = error(tmp_path, with_(region={"preset": "sqare"}))
    assert exc.field == "region.preset" and "did you mean 'square'" in exc.message


@pytest.mark.parametrize("sigma", [0, -1.8])
def test_non_positive_sigma(tmp_path, sigma):
    dens = {"kind": "gaussian_mixture", "components": [{"mean": [5, 5], "sigma": sigma}]}
    exc = error(tmp_path, with_(density=dens))
    assert exc.field == "density.components.0.sigma" and "positive" in exc.message
    dens = {"kind": "basis", "centers": [[5, 5]], "weights": [1], "sigma": sigma}
    exc = error(tmp_path, with_(density=dens))
    assert exc.field == "density.sigma"


def test_bad_covariance(tmp_path):
    dens = {"kind": "gaussian_mixture", "components": [{"mean": [5, 5], "cov": [[1, 2], [2, 1]]}]}
    exc = error(tmp_path, with_(density=dens))
    assert exc.field == "density.components.0.cov" and "positive definite" in exc.message


def test_basis_weights_count(tmp_path):
    dens = {"kind": "basis", "centers": [[5, 5], [1, 1]], "weights": [1], "sigma": 1}
    exc = error(tmp_path, with_(density=dens))
    assert exc.field == "density.weights" and "2 centers" in exc.message


def test_density_key_of_other_kind(tmp_path):
    exc = error(tmp_path, with_(density={"kind": "uniform", "sigma": 1.0}))
    assert exc.field == "density.sigma" and "uniform" in exc.message


def test_count_position_mismatch(tmp_path):
    data = with_()
    data["agents"][0]["count"] = 3
    exc = error(tmp_path, data)
    assert exc.field == "agents.0.positions" and "2 positions for count 3" in exc.message


def test_headings_mismatch(tmp_path):
    data = with_()
    data["agents"][1]["headings"] = [0, 1]
    exc = error(tmp_path, data)
    assert exc.field == "agents.1.headings"


def test_velocities_only_for_double_integrators(tmp_path):
    data = with_()
    data["agents"][0]["velocities"] = [[0, 0], [0, 0]]
    exc = error(tmp_path, data)
    assert exc.field == "agents.0.velocities" and "double_integrator" in exc.message


def test_gain_of_another_kind(tmp_path):
    data = with_()
    data["agents"][0]["gains"] = {"k1": 3}
    exc = error(tmp_path, data)
    assert exc.field == "agents.0.gains.k1" and "double_integrator gain" in exc.message
    data["agents"][0]["gains"] = {"k": -1}
    assert error(tmp_path, data).field == "agents.0.gains.k"


def test_controller_only_for_unicycles(tmp_path):
    data = with_()
    data["agents"][0]["controller"] = "polar"
    assert error(tmp_path, data).field == "agents.0.controller"


def test_missing_agents(tmp_path):
    exc = error(tmp_path, {"name": "x"})
    assert exc.field == "agents" and "required" in exc.message


def test_missing_count_without_positions(tmp_path):
    exc = error(tmp_path, {"agents": [{"kind": "unicycle"}]})
    assert exc.field == "agents.0.count"


def test_yaml_syntax_error_names_line(tmp_path):
    text = "name: x\nagents:\n  - kind: unicycle\n    positions: [[1, 2]\ntiming: {}\n"
    exc = error(tmp_path, text)
    assert exc.field.startswith("line ") and "YAML syntax error" in exc.message
    assert 4 <= int(exc.field.split()[1].rstrip(",")) <= 5


def test_duplicate_key(tmp_path):
    exc = error(tmp_path, "timing: {comm_step: 0.1}\ntiming: {comm_step: 0.2}\nagents: []\n")
    assert exc.field == "line 2, column 1" and "duplicate key 'timing'" in exc.message


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "nope.yaml")
    assert "no such file" in str(info.value) and "nope.yaml" in str(info.value)


def test_empty_file(tmp_path):
    assert "empty" in error(tmp_path, "").message


def test_missing_fmu_file(tmp_path):
    data = with_()
    data["agents"][1]["fmu"] = "own.fmu"
    exc = error(tmp_path, data)
    assert exc.field == "agents.1.fmu" and "own.fmu" in exc.message


def test_adaptive_needs_basis_density(tmp_path):
    exc = error(tmp_path, with_(adaptive={"gamma_a": 20}))
    assert exc.field == "adaptive"
    exc = error(tmp_path, with_(adaptive={"gama_a": 20}))
    assert exc.field == "adaptive.gama_a" and "did you mean 'gamma_a'" in exc.message
    exc = error(tmp_path, with_(adaptive={"weighting": {"kind": "linear"}}))
    assert exc.field == "adaptive.weighting.kind"


def test_adaptive_per_parameter_gains_and_bounds(tmp_path):
    dens = {"kind": "basis", "centers": [[5, 5], [2, 2]], "weights": [1, 0.5], "sigma": 1.8,
            "constant": 0.001}
    s = load_scenario(write(tmp_path, with_(density=dens, adaptive={
        "estimate_constant": True, "Gamma": [1e-3, 1e-3, 1e-8], "a_min": [0.1, 0.1, 0.1], "memory": "instantaneous"})))
    assert s.adaptive.Gamma == (1e-3, 1e-3, 1e-8) and s.adaptive.estimate_constant
    cases = [({"Gamma": [1e-3, 1e-3]}, "adaptive.Gamma", "2 entries for 3"),
             ({"Gamma": [1e-3, 0, 1e-3]}, "adaptive.Gamma.1", "positive"),
             ({"a_min": [0.1, 0.1, 0.2]}, "adaptive.a_min.2", "constant's weight"),
             ({"a_min": 0.2}, "adaptive.a_min", "above"),
             ({"memory": "forgetting"}, "adaptive.forgetting", "positive"),
             ({"a_hat0": [1, 1]}, "adaptive.a_hat0", "3 non-negative")]
    for extra, field, text in cases:
        exc = error(tmp_path, with_(density=dens, adaptive={"estimate_constant": True, "a_min": [0.1, 0.1, 0.1],
                                                            **extra}))
        assert exc.field == field and text in exc.message, (extra, exc.field, exc.message)


def test_feature_sections_defaults(tmp_path):
    dens = {"kind": "basis", "centers": [[5, 5]], "weights": [1], "sigma": 1.8}
    s = load_scenario(write(tmp_path, with_(density=dens, adaptive={}, nonconvex={"heuristic": True})))
    assert s.adaptive.to_dict() == {"enabled": True, "gamma_a": 20.0, "Gamma": 0.01, "a_min": 0.1, "a_hat0": None,
                          "estimate_constant": False, "memory": "integral", "forgetting": 0.0,
                          "weighting": {"kind": "constant", "until": None, "rate": 1.0}, "zeta": 0.0,
                          "noise": {"std": 0.0, "seed": 0}}
    # w = 1 for ever with integral memory: Lambda is unbounded, the proof's assumption fails
    assert any("adaptive.weighting" in w and "not integrable" in w for w in s.warnings)
    for ok in ({"weighting": {"until": 30}}, {"weighting": {"kind": "exponential"}},
               {"memory": "forgetting", "forgetting": 0.1}, {"memory": "instantaneous"}):
        other = load_scenario(write(tmp_path, with_(density=dens, adaptive=ok)))
        assert not [w for w in other.warnings if "adaptive" in w], ok
    assert s.nonconvex.heuristic.to_dict() == {"d": 2.0, "c": 0.5, "clock": "seconds"}
    assert s.transport.kind == "inprocess" and s.transport.on_agent_loss == "continue"
    plain = load_scenario(write(tmp_path, BASE))
    assert plain.adaptive is None and plain.nonconvex is None
    exc = error(tmp_path, with_(nonconvex={"heuristic": {"clock": "minutes"}}))
    assert exc.field == "nonconvex.heuristic.clock"
    exc = error(tmp_path, with_(transport={"timeout": 0}))
    assert exc.field == "transport.timeout"


def test_coincident_starts(tmp_path):
    data = with_()
    data["agents"][1]["positions"] = [[2, 2]]
    exc = error(tmp_path, data)
    assert exc.field == "agents.1.positions.0" and "agents.0.positions.1" in exc.message


def test_exponent_without_dot_is_a_number(tmp_path):
    text = yaml.safe_dump(BASE) + "timing: {tolerance: 1e-3, rest_tolerance: 2E-4}\n"
    s = load_scenario(write(tmp_path, text))
    assert s.timing.tolerance == 1e-3 and s.timing.rest_tolerance == 2e-4
    s = load_scenario(write(tmp_path, BASE), ["timing.tolerance=5e-3"])
    assert s.timing.tolerance == 5e-3
