"""The fields of a study's results: the scalar fields of a run's summary.json, the derived ones, and
the wall-clock figures kept out of results.csv (so that a study gives the same results.csv
wherever and however often it runs)."""

import math

import numpy as np

# Every scalar field the master and the controllers write to summary.json (tests/test_study_fields.py
# runs each controller kind and checks that this list is complete).
SUMMARY_FIELDS = (
    "status", "reason", "converged", "cost_initial", "cost_final", "cost_centroid_initial",
    "cost_centroid_final", "sim_time", "steps", "outer_steps", "dropped_messages",
    "time_outside", "max_excursion", "hole_entries", "cost_geodesic_initial", "cost_geodesic_final",
    "parameter_error_initial", "parameter_error_final", "estimate_spread_final", "cost_estimated_initial",
    "cost_estimated_final", "pose_age_mean_s", "cell_error_final",
)
# Wall-clock figures: they differ from run to run; runs.jsonl keeps each run's wall time.
TIMING_FIELDS = ("wall_time_s", "estimator_ms_per_comm_step", "adaptive_ms_per_outer_step")
NOT_RESULTS = TIMING_FIELDS + ("name",)      # name: the base scenario's, the same in every run

DERIVED = {
    "time_to_converge": "`sim_time` of a run that converged (every agent within `timing.tolerance` "
                        "of its centroid and at rest), empty for the others: its count says how many "
                        "runs converged",
    "agents_lost": "the number of agents lost during the run",
    "cost_centroid_reduction": "1 - cost_centroid_final / cost_centroid_initial (the thesis' \"51.6% "
                               "reduction\" is 0.516)",
    "settling_time": "the time after which H_centroid stays within 1 % of its whole change from its "
                     "final value (from outer.csv; defined for runs that do not converge too)",
}
SETTLING_FRACTION = 0.01
KNOWN = SUMMARY_FIELDS + tuple(DERIVED)


def is_timing(name):
    return name in TIMING_FIELDS or "_ms_per_" in name


def _number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def derived(summary):
    """The derived fields of one run's summary."""
    initial, final = summary.get("cost_centroid_initial"), summary.get("cost_centroid_final")
    return {
        "time_to_converge": summary.get("sim_time") if summary.get("status") == "converged" else None,
        "agents_lost": len(summary.get("agents_lost") or ()),
        "cost_centroid_reduction": 1.0 - final / initial if _number(initial) and _number(final)
        and initial != 0 else None,
    }


def settling_time(t, y, fraction=SETTLING_FRACTION):
    """The first sample time after which `y` stays within `fraction` of its whole change from its
    final value: |y(t') - y[-1]| <= fraction |y[0] - y[-1]| for every later t'. None without samples."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if not len(t) or not np.isfinite(y).all():
        return None
    outside = np.flatnonzero(np.abs(y - y[-1]) > fraction * abs(y[0] - y[-1]))
    return float(t[0] if not len(outside) else t[min(outside[-1] + 1, len(t) - 1)])


def result_fields(summary, outer=None):
    """The scalar fields of a summary for results.csv, derived ones included (those of outer.csv
    when its columns are given), timing left out."""
    out = {k: v for k, v in summary.items() if not isinstance(v, (list, dict))
           and k not in NOT_RESULTS and not is_timing(k)}
    out.update(derived(summary))
    ok = outer is not None and "t" in outer and "H_centroid" in outer
    out["settling_time"] = settling_time(outer["t"], outer["H_centroid"]) if ok else None
    return out
