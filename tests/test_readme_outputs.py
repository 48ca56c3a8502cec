"""The README's printed outputs are what the commands print now: every `<!-- output: ... -->` block
is rerun by docs/readme_outputs.py (real runs in a scratch folder) and compared with the README."""

import difflib
import importlib.util
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("readme_outputs", ROOT / "docs" / "readme_outputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


readme_outputs = _script()


def test_the_readme_has_output_blocks_and_the_masks_work(tmp_path):
    found = readme_outputs.blocks(readme_outputs.README.read_text())
    assert len(found) >= 8
    assert all(body.startswith("\n") and body.endswith("\n\n") for _, body, _ in found)
    text = f"run directory {tmp_path}/runs/x\n  sim time 1 s in 20 steps, 21 outer steps, wall 0.25 s  \n"
    assert readme_outputs.mask(text, tmp_path) == ("run directory runs/x\n"
                                                   "  sim time 1 s in 20 steps, 21 outer steps, wall … s")


@pytest.mark.slow
@pytest.mark.timeout(1800)                 # every README run again: minutes, not a hang
def test_every_readme_output_block_is_current():
    found = readme_outputs.blocks(readme_outputs.README.read_text())
    with ThreadPoolExecutor(max_workers=2) as pool:
        fresh = list(pool.map(lambda b: readme_outputs.run_block(b[0], b[2]["indent"]), found))
    stale = []
    for (commands, body, _), new in zip(found, fresh):
        if new != body:
            diff = "".join(difflib.unified_diff(body.splitlines(True), new.splitlines(True), "README.md",
                                                "now", n=0))
            stale.append(f"{commands}\n{diff}")
    assert not stale, ("README outputs are stale; run .venv/bin/python docs/readme_outputs.py:\n"
                       + "\n".join(stale))
