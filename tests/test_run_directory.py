"""Where `hetcov run` writes: a new or empty directory, or an earlier hetcov run replaced with
--force (exactly its listed files removed); never anything else, never the scenario file; paths
relative to the current directory; the resolved scenario records the directory actually used."""

import json
from pathlib import Path

import pytest
import yaml

from hetcov import cli
from hetcov.contracts import MANIFEST_FILE, SCENARIO_FILE

SCENARIO = ("# my own comment, which must survive\n"
            "agents:\n  - kind: single_integrator\n    positions: [[1, 1], [2, 2], [8, 8]]\n"
            "timing: {stop_time: 0.5}\n")


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("s.yaml").write_text(SCENARIO)
    return tmp_path


def hetcov(capsys, *args):
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_a_new_directory_is_created_and_listed(here, capsys):
    code, out, err = hetcov(capsys, "run", "s.yaml", "--out", "runs/a", "--quiet")
    assert code == 0, err
    listed = (here / "runs/a" / MANIFEST_FILE).read_text().split()
    assert sorted(listed) == sorted(p.name for p in (here / "runs/a").iterdir() if p.name != MANIFEST_FILE)
    resolved = yaml.safe_load((here / "runs/a" / SCENARIO_FILE).read_text())
    assert resolved["output"]["dir"] == str(here / "runs/a")      # --out, not runs/<name>, and absolute
    assert resolved["name"] == "s"


def test_the_scenario_file_and_its_folder_are_never_written_over(here, capsys):
    Path("scenario.yaml").write_text(SCENARIO)
    for args in (["scenario.yaml", "--out", "."], ["scenario.yaml", "--out", ".", "--force"]):
        code, _, err = hetcov(capsys, "run", *args, "--quiet")
        assert code == 2 and "is not empty and is not a hetcov run" in err and err.count("\n") == 1
    assert Path("scenario.yaml").read_text() == SCENARIO
    assert sorted(p.name for p in here.iterdir()) == ["s.yaml", "scenario.yaml"]


def test_an_existing_file_as_out_or_output_dir_is_one_line(here, capsys):
    Path("taken").write_text("mine")
    code, _, err = hetcov(capsys, "run", "s.yaml", "--out", "taken")
    assert code == 2 and err == "hetcov: error: --out taken: is a file, not a directory; choose a new directory for the run\n"
    code, _, err = hetcov(capsys, "run", "s.yaml", "--set", "output.dir=taken")
    assert code == 2 and "run directory taken: is a file" in err
    assert Path("taken").read_text() == "mine"


def test_an_earlier_run_is_replaced_only_with_force_and_only_its_files(here, capsys):
    assert hetcov(capsys, "run", "s.yaml", "--quiet")[0] == 0                  # runs/s
    run = here / "runs" / "s"
    assert hetcov(capsys, "plot", str(run))[0] == 0
    assert hetcov(capsys, "export", str(run), "--format", "csv")[0] == 0
    assert hetcov(capsys, "report", str(run))[0] == 0
    (run / "notes.txt").write_text("my notes")
    (run / "plots" / "my_sketch.png").write_bytes(b"not hetcov's")
    code, _, err = hetcov(capsys, "run", "s.yaml", "--quiet")
    assert code == 2 and "holds an earlier run (status completed); add --force" in err
    before = (run / "summary.json").read_text()
    code, _, err = hetcov(capsys, "run", "s.yaml", "--quiet", "--force", "--set", "timing.stop_time=0.25")
    assert code == 0, err
    assert json.loads((run / "summary.json").read_text())["sim_time"] == 0.25 != json.loads(before)["sim_time"]
    # the earlier run's figures, exports and report are gone, the user's files are not
    assert not (run / "export").exists() and not (run / "report.html").exists()
    assert sorted(p.name for p in (run / "plots").iterdir()) == ["my_sketch.png"]
    assert (run / "notes.txt").read_text() == "my notes"
    assert "plots/density.png" not in (run / MANIFEST_FILE).read_text()


def test_a_folder_with_other_files_is_refused_even_with_force(here, capsys):
    (here / "data").mkdir()
    (here / "data" / "measurements.csv").write_text("1,2\n")
    code, _, err = hetcov(capsys, "run", "s.yaml", "--out", "data", "--force")
    assert code == 2 and "is not a hetcov run (measurements.csv)" in err
    assert sorted(p.name for p in (here / "data").iterdir()) == ["measurements.csv"]
    (here / "empty").mkdir()
    assert hetcov(capsys, "run", "s.yaml", "--out", "empty", "--quiet")[0] == 0


def test_a_run_stopped_before_its_first_files_counts_as_an_earlier_run(here, capsys):
    """Ctrl-C right after the run directory was claimed: only the manifest and what it lists."""
    run = here / "r"
    run.mkdir()
    (run / MANIFEST_FILE).write_text(f"{SCENARIO_FILE}\n")
    (run / SCENARIO_FILE).write_text("name: r\n")
    code, _, err = hetcov(capsys, "run", "s.yaml", "--out", "r")
    assert code == 2 and "holds an earlier run (no summary: it was interrupted" in err
    assert hetcov(capsys, "run", "s.yaml", "--out", "r", "--force", "--quiet")[0] == 0
    (run / "mine.txt").write_text("not hetcov's")
    (run / "summary.json").unlink()
    (run / "events.jsonl").unlink()                     # no longer a run, and a file of the user's
    code, _, err = hetcov(capsys, "run", "s.yaml", "--out", "r", "--force")
    assert code == 2 and "is not a hetcov run" in err and (run / "mine.txt").exists()


def test_rerunning_a_runs_own_scenario_into_it_is_refused(here, capsys):
    assert hetcov(capsys, "run", "s.yaml", "--out", "r", "--quiet")[0] == 0
    code, _, err = hetcov(capsys, "run", "r/scenario.yaml", "--out", "r", "--force")
    assert code == 2 and "the scenario being run, r/scenario.yaml, belongs to the earlier run" in err
    assert (here / "r" / "summary.json").exists()
    # ... and it runs again from anywhere into another directory
    assert hetcov(capsys, "run", "r/scenario.yaml", "--out", "r2", "--quiet")[0] == 0


def test_a_manifest_cannot_make_force_remove_files_outside(here, capsys):
    assert hetcov(capsys, "run", "s.yaml", "--out", "r", "--quiet")[0] == 0
    with open(here / "r" / MANIFEST_FILE, "a") as f:
        f.write("../s.yaml\n/etc/hostname\n")
    assert hetcov(capsys, "run", "s.yaml", "--out", "r", "--quiet", "--force")[0] == 0
    assert (here / "s.yaml").read_text() == SCENARIO


def test_run_names_are_file_name_safe(here, capsys):
    code, _, err = hetcov(capsys, "run", "s.yaml", "--set", "name=../../../../x")
    assert code == 2 and "name: expected a file-name-safe run name" in err
    assert sorted(p.name for p in here.iterdir()) == ["s.yaml"]
    Path("my scenario (v2).yaml").write_text(SCENARIO)
    assert hetcov(capsys, "run", "my scenario (v2).yaml", "--quiet")[0] == 0
    assert [p.name for p in (here / "runs").iterdir()] == ["my_scenario__v2_"]


def test_paths_are_relative_to_the_current_directory(here, capsys, monkeypatch):
    (here / "cfg").mkdir()
    (here / "cfg" / "zenoh.json5").write_text("{}\n")
    (here / "cfg" / "team.yaml").write_text(SCENARIO + "transport: {config: cfg/zenoh.json5}\n"
                                            "output: {dir: out/team}\n")
    assert hetcov(capsys, "run", "cfg/team.yaml", "--quiet")[0] == 0
    assert (here / "out" / "team" / "summary.json").exists()
    resolved = yaml.safe_load((here / "out/team/scenario.yaml").read_text())
    assert resolved["transport"]["config"] == str(here / "cfg" / "zenoh.json5")
    monkeypatch.chdir(here / "cfg")                         # from the scenario's folder the path is wrong
    code, _, err = hetcov(capsys, "run", "team.yaml", "--quiet")
    assert code == 2 and "transport.config: no such file" in err and "relative to the current directory" in err

