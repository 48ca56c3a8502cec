"""The contracts module is the one source of the agent contract: our C models declare exactly its
variables, with its gain defaults as their start values; and it imports nothing of ours."""

import ast
import math
from pathlib import Path

import pytest
from fmpy import read_model_description

from hetcov import contracts as C
from hetcov.fmus.build import fmu_path


@pytest.mark.parametrize("kind", C.KINDS)
def test_the_c_models_meet_the_contract(kind):
    md = read_model_description(str(fmu_path(kind)))
    var = {v.name: v for v in md.modelVariables}
    assert [n for n in C.INPUTS if var[n].causality == "input"] == list(C.INPUTS)
    assert [n for n in C.OUTPUTS if var[n].causality == "output"] == list(C.OUTPUTS)
    for name in C.KIND_GAINS[kind]:
        assert var[name].causality == "parameter"
        assert math.isclose(float(var[name].start), C.GAIN_DEFAULTS[name], rel_tol=1e-15), name
    others = set(C.GAINS) - set(C.KIND_GAINS[kind])
    assert not others & set(var), f"{kind} declares gains of other kinds: {others & set(var)}"
    starts = {"x0", "y0", "heading0"} | ({"vx0", "vy0"} if kind == C.DOUBLE_INTEGRATOR else set())
    assert starts <= set(var) and "solver_step" in var
    assert ("controller" in var) == (kind == C.UNICYCLE)
    if kind == C.UNICYCLE:
        assert int(var["controller"].start) == C.CONTROLLERS[C.DEFAULT_CONTROLLER]


def test_contracts_import_nothing_of_ours():
    tree = ast.parse(Path(C.__file__).read_text())
    imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in imported if m.startswith("hetcov") or m.startswith(".")]
