"""The README's study block (docs/study_outputs.py): it is there with its figure, and its table is
formatted from a study's stats.csv as the study directory holds it."""

import importlib.util
from pathlib import Path

from hetcov.study.results import csv_text
from hetcov.study.stats import STAT_COLUMNS

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("study_outputs", ROOT / "docs" / "study_outputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


study_outputs = _script()


def test_the_readme_has_the_study_block_and_its_figure():
    blocks = list(study_outputs.BLOCK.finditer(study_outputs.README.read_text()))
    assert [b["name"] for b in blocks] == ["polar_vs_projection"]
    assert (ROOT / "configs" / "studies" / "polar_vs_projection.yaml").is_file()
    body = blocks[0]["body"]
    if body.strip():                                   # written by a real run
        assert "runs in" in body and "on 2 worker processes" in body and "| law | runs |" in body
        assert (ROOT / "docs" / "figures" / "study_polar_vs_projection.png").is_file()


def test_the_table_from_a_stats_file(tmp_path):
    def stat(law, field, runs, count, mean, low, high):
        row = dict.fromkeys(STAT_COLUMNS)
        row.update(law=law, field=field, runs=runs, failed=0, count=count, mean=mean, ci95_low=low,
                   ci95_high=high)
        return row
    rows = [stat("polar", "cost_centroid_final", 50, 50, 0.56194, 0.5611, 0.56271),
            stat("polar", "time_to_converge", 50, 48, 33.62, 29.52, 37.73),
            stat("projection", "cost_centroid_final", 50, 50, 0.5621, 0.5614, 0.5628),
            stat("projection", "time_to_converge", 50, 0, None, None, None)]
    path = tmp_path / "stats.csv"
    path.write_text(csv_text(["law", "field", "runs", "failed"] + list(STAT_COLUMNS), rows))
    assert study_outputs.table(path, ["law"]).splitlines() == [
        "| law | runs | final H_centroid | time to converge [s] |",
        "|---|---|---|---|",
        "| polar | 50 | 0.5619 [0.5611, 0.5627] | 33.62 [29.52, 37.73] (48 of 50) |",
        "| projection | 50 | 0.5621 [0.5614, 0.5628] | none of 50 |"]
