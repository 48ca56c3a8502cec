"""Study files: the checks of every key (one line naming the file and field), every run loaded as a
scenario before anything runs, the shipped studies, and the reference page docs/studies.md."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hetcov.errors import ScenarioError
from hetcov.study.load import load_study

ROOT = Path(__file__).resolve().parents[1]
STUDIES = sorted((ROOT / "configs" / "studies").glob("*.yaml"))

SCENARIO = {"name": "tiny", "agents": [{"kind": "single_integrator", "positions": [[1, 1], [2, 1], [1, 2]]},
                                       {"kind": "unicycle", "positions": [[8, 8], [7, 8]]}],
            "timing": {"stop_time": 1}}


def write(tmp_path, study, scenario=SCENARIO):
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(scenario))
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({"scenario": "tiny.yaml", **study}, sort_keys=False))
    return path


GOOD = {"axes": [{"name": "law", "key": "agents.1.controller", "values": ["polar", "projection"]}]}


def test_a_good_study_loads_with_every_run_resolved(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    study = load_study(write(tmp_path, {**GOOD, "repetitions": {"count": 3, "random_starts": True}}))
    assert study.name == "study" and study.scenario == tmp_path / "tiny.yaml"
    assert study.out == tmp_path / "studies" / "study"
    assert len(study.runs) == 6 and study.run_columns() == ["law", "rep", "seed"]
    first = study.runs[0]
    assert first.dir == study.out / "runs" / "law=polar,rep=0"
    assert first.resolved["output"]["dir"] == str(first.dir)
    assert first.resolved["agents"][1]["controller"] == "polar"
    starts = {tuple(map(tuple, p.resolved["agents"][0]["positions"])) for p in study.runs}
    assert len(starts) == 3                    # one random start per repetition, shared by both laws
    assert yaml.safe_load(first.text) == first.resolved


def test_paths_are_relative_to_the_current_directory(tmp_path, monkeypatch):
    path = write(tmp_path, GOOD)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    with pytest.raises(ScenarioError, match="scenario: no such file: .*elsewhere/tiny.yaml .paths are relative"):
        load_study(path)
    monkeypatch.chdir(tmp_path)
    assert load_study(path, out="out").out == tmp_path / "out"


BAD = [
    ({"axes": [{"name": "a", "key": "timing.stop_time", "values": [1], "range": {"start": 0, "stop": 1, "num": 2}}]},
     "axes.0: give exactly one of values, range or random"),
    ({"axes": [{"name": "a", "key": "timing.stop_time"}]}, "axes.0: give exactly one of values, range or random"),
    ({"axes": [{"key": "timing.stop_time", "values": [1, 1]}]}, "axes.0.values: two values have the same label '1'"),
    ({"axes": [{"name": "a", "values": [1, 2]}]}, "axes.0: axis 'a' has no key and no generator uses it"),
    ({"axes": [{"values": [1, 2]}]}, "axes.0.name: is required when the axis has no key"),
    ({"axes": [{"name": "status", "key": "timing.stop_time", "values": [1]}]}, "axes.0.name: 'status' is a column"),
    ({"axes": [{"name": "a", "key": "x", "values": [1]}, {"name": "a", "key": "y", "values": [2]}]},
     "axes.1.name: 'a' is the name of axes.0 too"),
    ({"axes": [{"name": "a b", "key": "x", "values": [1]}]}, "axes.0.name: expected a file-name-safe"),
    ({"axes": [], "fields": ["cost_centorid_final"]}, "fields.0: not a summary field: 'cost_centorid_final'; "
                                                      "did you mean 'cost_centroid_final'?"),
    ({"axes": [], "fields": ["status"]}, "fields.0: not a summary field"),
    ({"axes": [], "repetitions": {"count": 0}}, "repetitions.count: must be positive"),
    ({"axes": [], "repetition": {"count": 2}}, "repetition: unknown key; did you mean 'repetitions'?"),
    ({"axes": [{"name": "d", "values": [1]}], "generate": [{"generator": "notch", "args": {"depth": "d"}}]},
     "generate.0.args: notch needs width"),
    ({"axes": [{"name": "d", "values": [1]}], "generate": [{"generator": "notch", "args": {"depth": "dd", "width": 2}}]},
     "generate.0.args.depth: no axis named 'dd'; did you mean 'd'?"),
    ({"axes": [{"name": "d", "values": [1]}], "generate": [{"generator": "notch", "args": {"depth": "d", "wide": 2}}]},
     "generate.0.args.wide: notch has no parameter 'wide'"),
    ({"axes": [{"name": "d", "values": [1, 12]}], "generate": [{"generator": "notch", "args": {"depth": "d", "width": 2}}]},
     "generate.0: notch: depth 12 must be less than the square's side 10"),
    ({"axes": [], "generate": [{"generator": "nosuch"}]}, "generate.0.generator: expected one of notch, random_starts"),
    ({**GOOD, "figures": [{"kind": "lines", "field": "time_outside", "x": "law"}]},
     "figures.0.field: 'time_outside' is not one of fields"),
    ({**GOOD, "figures": [{"kind": "lines", "field": "cost_centroid_final", "x": "lwa"}]},
     "figures.0.x: no axis named 'lwa'; did you mean 'law'?"),
    ({**GOOD, "figures": [{"kind": "heatmap", "field": "cost_centroid_final", "x": "law"}]},
     "figures.0.y: a heatmap needs y"),
    ({"axes": [{"name": "a", "key": "timing.stop_time", "range": {"start": 1, "stop": 0, "step": 1}}]},
     "axes.0.range.stop: must not be below start"),
    ({"axes": [{"name": "a", "key": "timing.stop_time", "range": {"start": 0, "stop": 1e9, "step": 1}}]},
     "axes.0.range.step: gives 1000000001 values; a study runs at most 100000"),
    ({"axes": [{"name": "a", "key": "x", "values": 5}]}, "axes.0.values: expected a list or a mapping, got 5"),
    ({"axes": [], "set": {"timing.stop_tim": 2}}, "run run: tiny.yaml: timing.stop_tim: unknown key"),
]


@pytest.mark.parametrize("study, message", BAD, ids=[m.split(":")[0] + str(i) for i, (_, m) in enumerate(BAD)])
def test_bad_study_files_name_the_file_and_field(tmp_path, monkeypatch, study, message):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, study)
    with pytest.raises(ScenarioError) as info:
        load_study(path)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and message in text, text
    assert "\n" not in text


def test_a_run_that_is_no_valid_scenario_stops_the_study_naming_the_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, {"axes": [{"name": "count", "key": "agents.0.placement.random.min_spacing",
                                      "values": [0.3, 9]}],
                            "set": {"agents.0.positions": None, "agents.0.count": 3}})
    with pytest.raises(ScenarioError) as info:
        load_study(path)
    assert str(info.value).startswith(f"{path}: run count=9: tiny.yaml: agents.0.placement.random: cannot "
                                      "place 3 agents 9 apart: ")


def test_the_command_line_gives_one_line_and_exit_2(tmp_path):
    path = write(tmp_path, {"axes": [{"name": "a", "key": "timing.stop_time", "values": [1, -1]}]})
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "study", str(path)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (f"hetcov: error: {path}: run a=-1: tiny.yaml: timing.stop_time: must be positive, "
                           "got -1\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.yaml", "tiny.yaml"]


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: p.stem)
def test_the_shipped_studies_load(path, monkeypatch):
    monkeypatch.chdir(ROOT)
    study = load_study(path.relative_to(ROOT), out="/nonexistent/study")
    assert study.runs and study.name == path.stem
    assert all(p.resolved["name"] for p in study.runs)


def test_the_shipped_studies_plan_from_the_command_line():
    for path in STUDIES:
        proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "study", str(path.relative_to(ROOT)),
                               "--plan"], cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr
        assert proc.stdout.startswith(f"{path.stem}: ") and " runs (" in proc.stdout


def test_reference_page_is_current():
    from hetcov.study.schema import reference_page
    assert (ROOT / "docs" / "studies.md").read_text() == reference_page(), \
        "regenerate: python -c 'from hetcov.study.schema import reference_page as r; " \
        "open(\"docs/studies.md\", \"w\").write(r())'"
