"""The fields of a study's results: the list of summary fields is complete for every controller
kind, wall-clock figures stay out of results.csv, and the derived fields against hand computations."""

import math
from pathlib import Path

import numpy as np
import pytest

from hetcov.cosim.master import run
from hetcov.scenario import load_scenario
from hetcov.study.fields import KNOWN, NOT_RESULTS, SUMMARY_FIELDS, derived, is_timing, result_fields, settling_time

ROOT = Path(__file__).resolve().parents[1]
KINDS = {"euclidean": "thesis/ch3_uniform_random.yaml", "heuristic": "thesis/ch5_nonconvex_heuristic.yaml",
         "plain non-convex": "thesis/ch5_nonconvex.yaml", "adaptive": "thesis/ch4_adaptive_random.yaml",
         "geodesic": "examples/geodesic_notch.yaml", "decentralised": "thesis/ch3_uniform_random.yaml",
         "decentralised adaptive": "examples/ch4_adaptive_consensus.yaml"}
SETS = {"decentralised": ["control.architecture=decentralised", "network.loss=0.1", "network.range=4"],
        "decentralised adaptive": ["control.architecture=decentralised", "network.delay=0.05"]}


@pytest.mark.parametrize("kind", KINDS)
def test_every_scalar_summary_field_is_known(kind):
    scenario = load_scenario(ROOT / "configs" / KINDS[kind], ["timing.stop_time=0.1", *SETS.get(kind, [])])
    summary = run(scenario, out_dir=None)
    scalars = {k for k, v in summary.items() if not isinstance(v, (list, dict))}
    unknown = {k for k in scalars if k not in SUMMARY_FIELDS and k not in NOT_RESULTS and not is_timing(k)}
    assert not unknown, f"add to hetcov.study.fields.SUMMARY_FIELDS (or TIMING_FIELDS): {sorted(unknown)}"
    fields = result_fields(summary)
    assert "wall_time_s" not in fields and not any(is_timing(k) for k in fields)
    assert set(fields) <= set(KNOWN)


def test_derived_fields_by_hand():
    s = {"status": "converged", "sim_time": 12.5, "cost_centroid_initial": 0.8, "cost_centroid_final": 0.6,
         "agents_lost": [{"id": 3, "time": 1.0}]}
    assert derived(s) == {"time_to_converge": 12.5, "agents_lost": 1,
                          "cost_centroid_reduction": pytest.approx(0.25, rel=1e-15)}
    s.update(status="completed", cost_centroid_initial=None)
    assert derived(s) == {"time_to_converge": None, "agents_lost": 1, "cost_centroid_reduction": None}


def test_settling_time_against_a_closed_form():
    # y = e^{-t}: |y(t) - y(T)| <= 0.01 |1 - y(T)| first holds at t* = -ln(0.01 (1 - e^{-T}) + e^{-T})
    T, h = 20.0, 1e-3
    t = np.arange(0, T + h / 2, h)
    y = np.exp(-t)
    exact = -math.log(0.01 * (1 - math.exp(-T)) + math.exp(-T))
    assert settling_time(t, y) == pytest.approx(exact, abs=h)
    assert settling_time(t, y) >= exact - 1e-12                  # the first sample inside, never before
    assert settling_time([0, 1, 2], [5, 5, 5]) == 0.0
    wobble = np.array([1.0, 0.1, 0.5, 0.0, 0.0])                 # leaves the band at t = 2, back at t = 3
    assert settling_time(np.arange(5.0), wobble) == 3.0
    assert settling_time([], []) is None
