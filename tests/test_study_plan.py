"""A study's plan: axis values (lists, ranges, seeded samples), labels, the grid of points, the order
of the overrides, and the named generators (their regions against closed forms)."""

import numpy as np
import pytest
import shapely

from hetcov.scenario.load import apply_override, parse_yaml
from hetcov.scenario.schema import FieldError, check
from hetcov.study import schema
from hetcov.study.generators import notch, random_starts
from hetcov.study.plan import expand_axis, plan_runs, set_text


def axis(**kw):
    return check(kw, schema.Axis, "axes.0")


def values(**kw):
    return list(expand_axis(axis(name="a", **kw), "axes.0").values)


def test_ranges_include_the_stop_when_the_steps_reach_it():
    assert values(range={"start": 0, "stop": 4, "step": 1}) == [0, 1, 2, 3, 4]
    assert values(range={"start": 0, "stop": 1, "step": 0.25}) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert values(range={"start": 0, "stop": 0.3, "step": 0.1}) == [0.0, 0.1, 0.2, 0.3]
    assert values(range={"start": 0, "stop": 0.95, "step": 0.1})[-1] == 0.9
    assert values(range={"start": 1, "stop": 2, "num": 5}) == [1.0, 1.25, 1.5, 1.75, 2.0]
    assert all(isinstance(v, int) for v in values(range={"start": 2, "stop": 10, "step": 4}))


def test_random_samples_are_seeded_and_within_bounds():
    a = values(random={"count": 20, "seed": 3, "low": 0.5, "high": 4})
    assert a == values(random={"count": 20, "seed": 3, "low": 0.5, "high": 4})
    assert a != values(random={"count": 20, "seed": 4, "low": 0.5, "high": 4})
    assert min(a) >= 0.5 and max(a) <= 4 and len(set(a)) == 20
    assert a == np.random.default_rng(3).uniform(0.5, 4, 20).tolist()
    ints = values(random={"count": 50, "seed": 0, "low": 1, "high": 3, "integer": True})
    assert set(ints) == {1, 2, 3} and all(isinstance(v, int) for v in ints)


def test_labels_name_values_and_stay_distinct():
    ax = expand_axis(axis(name="a", values=[0.1, 0.2, 1e-5, "polar", {"d": 2}, None, True]), "axes.0")
    assert ax.labels == ("0.1", "0.2", "1e-05", "polar", "v4", "v5", "true")
    assert ax.columns == (0.1, 0.2, 1e-5, "polar", "v4", "v5", True)
    close = expand_axis(axis(name="a", values=[0.1234567, 0.1234568]), "axes.0")
    assert close.labels == ("0.1234567", "0.1234568")        # 6 digits would merge them
    named = expand_axis(axis(name="m", key="nonconvex", values={"plain": {"heuristic": {"d": 0}},
                                                                 "geodesic": {"partition": "geodesic"}}),
                        "axes.0")
    assert named.labels == named.columns == ("plain", "geodesic")
    with pytest.raises(FieldError, match="same label"):
        expand_axis(axis(name="a", values=[1, 1]), "axes.0")
    with pytest.raises(FieldError, match="exactly one of values, range or random"):
        expand_axis(axis(name="a", values=[1], range={"start": 0, "stop": 1, "num": 2}), "axes.0")
    with pytest.raises(FieldError, match="file-name safe"):
        expand_axis(axis(name="a", values={"a b": 1}), "axes.0")


@pytest.mark.parametrize("value", ["polar", 0.1, 1e-12, 3, True, None, [[0.0, 1.5], [2.0, 3.0]],
                                   {"heuristic": {"d": 2, "c": 0.5}}, "yes", "1e3", "a: b", ""])
def test_set_text_round_trips_through_the_override_parser(value):
    text = set_text("x.y", value)
    assert text.startswith("x.y=")
    assert apply_override({}, text) == {"x": {"y": value}}


BASE = {"agents": [{"kind": "single_integrator", "positions": [[1, 1], [2, 2]]},
                   {"kind": "unicycle", "count": 3, "placement": {"random": {"seed": 5, "min_spacing": 0.5}}}]}


def test_the_grid_of_points_and_the_order_of_overrides():
    a = expand_axis(axis(name="k", key="agents.0.gains.k", values=[1, 3]), "axes.0")
    b = expand_axis(axis(name="depth", values=[2, 4]), "axes.1")
    reps = check({"count": 2, "seed": 10, "random_starts": True, "seed_keys": ["adaptive.noise.seed"]},
                 schema.Repetitions)
    runs = plan_runs(BASE, ["timing.stop_time=5"], [a, b], [("notch", {"depth": "depth", "width": 2})], reps)
    assert [r.id for r in runs][:3] == ["k=1,depth=2,rep=0", "k=1,depth=2,rep=1", "k=1,depth=4,rep=0"]
    assert len(runs) == 8 and len({r.id for r in runs}) == 8
    r = runs[1]
    assert r.point == (("k", 1), ("depth", 2)) and r.rep == 1 and r.seed == 11
    assert r.overrides[0] == "timing.stop_time=5"
    assert r.overrides[1] == "agents.0.gains.k=1"
    assert r.overrides[2].startswith("region={exterior: [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [6.0, 10.0], [6.0, 8.0]")
    assert r.overrides[3:6] == ("agents.0.positions=null", "agents.0.count=2", "agents.0.placement.random.seed=11")
    assert r.overrides[6:9] == ("agents.1.positions=null", "agents.1.count=3", "agents.1.placement.random.seed=11")
    assert r.overrides[-1] == "adaptive.noise.seed=11"
    data = {"agents": [dict(g) for g in BASE["agents"]]}
    for text in r.overrides:
        apply_override(data, text)
    assert data["agents"][1]["placement"] == {"random": {"seed": 11, "min_spacing": 0.5}}   # kept
    assert data["agents"][0]["count"] == 2 and data["agents"][0]["positions"] is None


def test_without_axes_or_repetitions_a_study_is_one_run():
    reps = check({}, schema.Repetitions)
    (run,) = plan_runs(BASE, [], [], [], reps)
    assert (run.id, run.point_id, run.overrides, run.seed) == ("run", "all", (), None)


@pytest.mark.parametrize("depth, width, center", [(5, 3.34, None), (2.5, 2, 3), (9, 8, 5), (0.5, 0.5, 9)])
def test_the_notch_generator_against_its_closed_form(depth, width, center):
    exterior = notch(None, depth, width, center)["region"]["exterior"]
    poly = shapely.Polygon(exterior)
    assert poly.is_valid and poly.area == pytest.approx(100 - depth * width, abs=1e-12)
    c = 5 if center is None else center
    assert shapely.contains_xy(poly, c, 10 - depth - 1e-6) and not shapely.contains_xy(poly, c, 10 - depth + 1e-6)
    assert not shapely.contains_xy(poly, c - width / 2 + 1e-6, 9.999)
    assert shapely.contains_xy(poly, c - width / 2 - 1e-6, 9.999)


def test_the_notch_generator_reproduces_the_thesis_notch():
    from hetcov.geometry.region import Region
    mine = shapely.Polygon(notch(None, 5, 10 / 3)["region"]["exterior"])
    thesis = Region.from_preset("notch").polygon
    assert mine.symmetric_difference(thesis).area < 1e-12


@pytest.mark.parametrize("args, message", [({"depth": 10, "width": 2}, "less than the square's side"),
                                           ({"depth": 2, "width": 10}, "does not fit"),
                                           ({"depth": -1, "width": 2}, "positive"),
                                           ({"depth": 2, "width": 2, "center": 0.5}, "does not fit")])
def test_the_notch_generator_refuses_impossible_notches(args, message):
    with pytest.raises(ValueError, match=message):
        notch(None, **args)


def test_random_starts_keep_counts_and_refuse_bad_bases():
    out = random_starts(BASE, 7, min_spacing=0.2)
    assert out["agents.0.count"] == 2 and out["agents.1.count"] == 3
    assert out["agents.1.placement.random.min_spacing"] == 0.2
    with pytest.raises(ValueError, match="integer"):
        random_starts(BASE, 1.5)
    with pytest.raises(ValueError, match="neither count nor positions"):
        random_starts({"agents": [{"kind": "unicycle"}]}, 1)
    assert parse_yaml(set_text("a", out["agents.0.placement.random.seed"]).split("=", 1)[1]) == 7
