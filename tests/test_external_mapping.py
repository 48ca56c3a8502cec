"""Mapping mistakes give one line naming the agent group, the variable and what the FMU offers;
`inspect` describes real FMUs and proposes mappings that resolve."""

import argparse
import zipfile

import numpy as np
import pytest
import yaml

from hetcov.agents.fmu_agent import FmuAgent
from hetcov.agents.inspect import add_inspect_parser, describe, propose_mapping
from hetcov.agents.check import check_agent, check_agents
from hetcov.agents.mapping import MappingError, parse_mapping, read_description
from hetcov.errors import HetcovError, ScenarioError
from hetcov.contracts import AgentSpec
from tests.test_external_fmus import FMI3_MAP, ME_MAP, SI_MAP, fmus, params  # noqa: F401 (fixture)


def spec(path, mapping, group=1, **kw):
    return AgentSpec(id=4, kind="single_integrator", group=group, fmu=path, parameters=params(**kw),
                     mapping=mapping)


def error_of(path, mapping, **kw):
    with pytest.raises(HetcovError) as info:
        check_agent(spec(path, mapping, **kw))
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith("agent group 1: agents.1")
    return text


def with_(base, section, **entries):
    mapping = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    mapping[section] = dict(mapping.get(section, {}), **entries)
    return mapping


def test_good_mappings_pass_the_check(fmus):
    for name, mapping in (("ExtSingleIntegrator.fmu", SI_MAP), ("ExtSiFmi3.fmu", FMI3_MAP),
                          ("ExtSiMe.fmu", ME_MAP)):
        check_agent(spec(fmus[name], mapping))
    check_agents([spec(fmus["ExtSiMe.fmu"], ME_MAP, group=g) for g in (0, 0, 1)])


def test_missing_variable_names_it_and_offers_the_closest(fmus):
    text = error_of(fmus["ExtSingleIntegrator.fmu"], with_(SI_MAP, "outputs", x="pos_xx"))
    assert "agents.1.mapping.outputs.x" in text
    assert "no variable 'pos_xx'" in text and "did you mean 'pos_x'?" in text
    assert "its outputs: pos_x, pos_y, psi_deg, steps" in text


def test_wrong_causality(fmus):
    text = error_of(fmus["ExtSingleIntegrator.fmu"], with_(SI_MAP, "inputs", x_ref="pos_x"))
    assert "inputs.x_ref" in text and "'pos_x' has causality output, needs input" in text
    assert "it offers u_x_target, u_y_target" in text
    text = error_of(fmus["ExtSingleIntegrator.fmu"], with_(SI_MAP, "outputs", y="gain"))
    assert "'gain' has causality parameter, needs output" in text and "pos_x, pos_y, psi_deg" in text
    text = error_of(fmus["ExtSiFmi3.fmu"], with_(FMI3_MAP, "initial", y0="vel_n"))
    assert "initial.y0" in text and "cannot be set before the run" in text and "k_p, east, north" in text


def test_wrong_type(fmus):
    text = error_of(fmus["ExtSingleIntegrator.fmu"], with_(SI_MAP, "outputs", heading="steps"))
    assert "outputs.heading" in text and "'steps' is Integer, needs a scalar Real/Float64" in text
    assert "it offers pos_x, pos_y, psi_deg" in text
    text = error_of(fmus["ExtSingleIntegrator.fmu"], dict(SI_MAP, set={"hold": 2.5}))
    assert "set.hold" in text and "'hold' is Boolean" in text
    text = error_of(fmus["ExtSingleIntegrator.fmu"], dict(SI_MAP, set={"gain": "fast"}))
    assert "'gain' is Real; 'fast' is not a number" in text


def test_missing_platform_binary(fmus, tmp_path):
    src = fmus["ExtSingleIntegrator.fmu"]
    stripped = tmp_path / "NoLinux.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(stripped, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/linux"):
                zout.writestr(item, zin.read(item.filename))
    text = error_of(stripped, SI_MAP)
    assert "agents.1.fmu" in text and "no binary for this machine" in text
    assert "binaries/linux64/ExtSingleIntegrator.so is missing" in text and "win64" in text


def test_fmu_that_fails_to_instantiate(fmus, tmp_path):
    broken = tmp_path / "Broken.fmu"
    src = fmus["ExtSingleIntegrator.fmu"]
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, b"not a shared library" if item.filename.endswith(".so") else data)
    text = error_of(broken, SI_MAP)
    assert "agents.1.fmu" in text and "cannot load the FMU's binary" in text
    # instantiates, but its initialisation rejects the gain
    text = error_of(fmus["ExtSingleIntegrator.fmu"], SI_MAP, k=-1.0)
    assert "failed to instantiate or initialise" in text


def test_required_and_unplaceable_contract_variables(fmus):
    text = error_of(fmus["ExtSiMe.fmu"], {k: v for k, v in ME_MAP.items() if k != "inputs"})
    assert "mapping.inputs.x_ref: required" in text and "tx, ty" in text
    text = error_of(fmus["ExtSiFmi3.fmu"], {k: v for k, v in FMI3_MAP.items() if k != "initial"})
    assert "initial.x0: needs a variable that sets the start position" in text and "east, north" in text
    text = error_of(fmus["ExtSiFmi3.fmu"], {k: v for k, v in FMI3_MAP.items() if k != "parameters"})
    assert "parameters.k" in text and "no such parameter" in text and "k_p" in text
    text = error_of(fmus["ExtSiFmi3.fmu"], dict(FMI3_MAP, interface="model-exchange"))
    assert "no Model Exchange interface; it offers Co-Simulation" in text
    # explicit null: keep the FMU's own start position, and say nothing
    free = with_({k: v for k, v in FMI3_MAP.items() if k != "initial"}, "initial", x0=None, y0=None)
    agent = FmuAgent(fmus["ExtSiFmi3.fmu"], "free", params(), mapping=free)
    assert np.allclose(agent.initialize()[:2], [2.0, 3.0])      # its local origin, in world frame
    assert "x0" in agent.ignored and "y0" in agent.ignored
    agent.close()


def test_structural_mistakes():
    for raw, field, words in [({"outputz": {}}, "outputz", "unknown section"),
                              ({"outputs": {"z": "pos_z"}}, "outputs.z", "not a contract name"),
                              ({"outputs": {"heading": {"name": "psi", "scale": 0}}}, "outputs.heading.scale", "must not be 0"),
                              ({"outputs": {"heading": {"nam": "psi"}}}, "outputs.heading", "unknown key 'nam'"),
                              ({"inputs": {"x_ref": 3}}, "inputs.x_ref", "expected an FMU variable name"),
                              ({"interface": "hybrid"}, "interface", "co-simulation or model-exchange"),
                              ({"set": {"a": [1, 2]}}, "set.a", "expected a number")]:
        with pytest.raises(MappingError) as info:
            parse_mapping(raw)
        assert info.value.field == field and words in str(info.value)


def test_scenario_error_form_and_missing_file(fmus, tmp_path):
    with pytest.raises(ScenarioError) as info:
        check_agent(spec(fmus["ExtSingleIntegrator.fmu"], with_(SI_MAP, "outputs", x="pos_xx")),
                    source="team.yaml")
    assert str(info.value).startswith("team.yaml: agents.1.mapping.outputs.x: no variable 'pos_xx'")
    with pytest.raises(HetcovError, match=r"agents\.1\.fmu: no such FMU file"):
        check_agent(spec(tmp_path / "nope.fmu", SI_MAP))
    bad = tmp_path / "bad.fmu"
    bad.write_text("hello")
    with pytest.raises(HetcovError, match="is not a readable FMU"):
        check_agent(spec(bad, SI_MAP))


def test_inspect_describes_and_proposes_a_working_mapping(fmus):
    text = describe(fmus["ExtSingleIntegrator.fmu"])
    assert "FMI 2.0" in text and "Co-Simulation" in text and "binary for this machine: yes" in text
    assert "psi_deg" in text and "heading: {name: psi_deg, scale: deg}" in text
    for name in ("ExtSingleIntegrator.fmu", "ExtSiFmi3.fmu", "ExtSiMe.fmu"):
        md = read_description(fmus[name])
        group = yaml.safe_load(propose_mapping(md, name))["agents"][0]
        assert group["fmu"] == name
        check_agent(spec(fmus[name], group["mapping"]))
    # the proposal for the PythonFMU example is exactly the hand-written mapping
    group = yaml.safe_load(propose_mapping(read_description(fmus["ExtSingleIntegrator.fmu"])))["agents"][0]
    proposed = {k: {n: v for n, v in s.items() if v is not None} for k, s in group["mapping"].items()
                if isinstance(s, dict)}
    assert proposed == SI_MAP


def test_inspect_parser_and_errors(fmus, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    add_inspect_parser(parser.add_subparsers())
    args = parser.parse_args(["inspect", str(fmus["ExtSiMe.fmu"])])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "Model Exchange" in out and "continuous states: 2" in out and "vx: der_px" in out
    args = parser.parse_args(["inspect", str(tmp_path / "missing.fmu")])
    with pytest.raises(HetcovError, match="no such FMU file"):
        args.func(args)
