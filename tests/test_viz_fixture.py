"""A small synthetic run directory: raster Lloyd dynamics made with numpy alone, written by the
real run-directory writer, so the viz tests do not depend on the co-simulation. Tests on real runs
are in test_viz_real.py and test_rundir.py."""

from pathlib import Path

import numpy as np

from hetcov.control.base import OuterDecision
from hetcov.results.rundir import RunRecorder

KINDS = ["single_integrator", "double_integrator", "unicycle"]
CENTERS = [[x, y] for y in (1.667, 5.0, 8.333) for x in (1.667, 5.0, 8.333)]


def _scenario(n, adaptive, nonconvex):
    counts = [n - 2 * (n // 3), n // 3, n // 3]
    rng = np.random.default_rng(3)
    agents = []
    for kind, c in zip(KINDS, counts):
        pos = rng.uniform(0.5, 3.0, size=(c, 2))
        agents.append({"kind": kind, "count": c, "positions": pos.round(3).tolist()})
    sc = {
        "name": "viz_fixture" + ("_adaptive" if adaptive else "") + ("_nonconvex" if nonconvex else ""),
        "region": {"preset": "L-obstacle" if nonconvex else "square"},
        "density": ({"kind": "basis", "normalise": True, "centers": CENTERS, "sigma": 1.8,
                     "weights": [1000 if i in (0, 8) else 0.1 for i in range(9)], "constant": 0.0}
                    if adaptive else {"kind": "uniform", "normalise": True}),
        "agents": agents,
        "timing": {"comm_step": 0.1, "outer_period": 0.1, "stop_time": 6.0, "solver_step": 0.01,
                   "tolerance": 1e-3, "rest_tolerance": 1e-3},
        "control": {"mass_input": "cell", "integration": "exact", "move": "dynamics"},
        "adaptive": {"enabled": True, "gamma_a": 20, "Gamma": 0.01, "a_min": 0.1} if adaptive else None,
        "nonconvex": {"heuristic": {"d": 2, "c": 0.5}, "partition": "euclidean"} if nonconvex else None,
        "transport": {"kind": "inprocess", "connect": None, "on_agent_loss": "continue"},
    }
    init = np.vstack([np.asarray(a["positions"]) for a in agents])
    kinds = np.concatenate([[k] * c for k, c in zip(KINDS, counts)])
    return sc, init, kinds


def make_run_dir(path, n=8, steps=60, adaptive=False, nonconvex=False, write_npz=True, truncate_csv=False):
    from hetcov.scenario.load import region_and_density
    from hetcov.viz.fields import raster, outside_distance

    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    sc, p, kinds = _scenario(n, adaptive, nonconvex)
    region_obj, density = region_and_density(sc, path / "scenario.yaml")
    region = region_obj.polygon
    X, Y, inside, area = raster(region, 60)
    q = np.column_stack([X[inside], Y[inside]])
    w = density(q) * area
    h = sc["timing"]["comm_step"]
    t = np.arange(steps + 1) * h
    P, HD, V, S, M, C, Hs, Hc = [], [], [], [], [], [], [], []
    heading = np.zeros(n)
    for k in range(steps + 1):
        owner = np.argmin(((q[:, None, :] - p[None]) ** 2).sum(-1), axis=1)
        mass = np.bincount(owner, weights=w, minlength=n)
        first = np.stack([np.bincount(owner, weights=w * q[:, j], minlength=n) for j in (0, 1)], 1)
        cent = np.where(mass[:, None] > 0, first / np.maximum(mass, 1e-300)[:, None], p)
        Hs.append(0.5 * (w * ((q - p[owner]) ** 2).sum(1)).sum())
        Hc.append(0.5 * (w * ((q - cent[owner]) ** 2).sum(1)).sum())
        v = -1.5 * (p - cent)
        heading = np.where(np.hypot(*v.T) > 1e-9, np.arctan2(v[:, 1], v[:, 0]), heading)
        P.append(p.copy()); HD.append(heading.copy()); V.append(v); S.append(cent); M.append(mass); C.append(cent)
        p = p + h * v
    P, HD, V, S, M, C = map(np.asarray, (P, HD, V, S, M, C))
    ids = np.arange(n)
    extras = [{} for _ in t]
    artifacts = {}
    summary = {"name": sc["name"], "status": "completed", "reason": "stop_time",
               "cost_initial": float(Hs[0]), "cost_final": float(Hs[-1]), "cost_centroid_initial": float(Hc[0]),
               "cost_centroid_final": float(Hc[-1]), "converged": False, "sim_time": float(t[-1]),
               "steps": steps, "outer_steps": steps + 1, "wall_time_s": 0.5,
               "agents": [{"id": int(i), "kind": str(kinds[i]), "final_position": P[-1, i].tolist()} for i in ids],
               "agents_lost": [], "dropped_messages": 0}
    if adaptive:
        a_true = np.asarray(sc["density"]["weights"], float)
        rng = np.random.default_rng(1)
        a0 = np.full((n, 9), 0.1) + rng.uniform(0, 5, (n, 9))
        frac = np.exp(-t / 2.0)[:, None, None]
        a_hat = a_true[None, None] * (1 - frac) + a0[None] * frac
        err = np.linalg.norm(a_hat - a_true, axis=2).mean(axis=1)
        for k in range(len(t)):
            extras[k] = {"param_error": err[k], "a_hat": a_hat[k]}
        summary.update(parameter_error_initial=float(err[0]), parameter_error_final=float(err[-1]))
        artifacts["final_estimates.npz"] = {"a_hat": a_hat[-1], "a_true": a_true,
                                            "centers": np.asarray(CENTERS), "sigma": np.asarray(1.8)}
    if nonconvex:
        d = outside_distance(P, region)
        for k in range(len(t)):
            extras[k] = {"time_outside": float((d[:k] > 0).sum() * h)}
        artifacts["excursions.npz"] = {"t": t, "outside_distance": d}
        summary.update(time_outside=float((d[:-1] > 0).sum() * h), max_excursion=float(d.max()))
    # the real writer, fed as the master feeds it
    recorder = RunRecorder(path, sc, ids.tolist(), kinds.tolist())
    recorder.event(0.0, "start", agents=n)
    for k in range(steps + 1):
        recorder.outer_sample(t[k], OuterDecision(setpoints=S[k], masses=M[k], centroids=C[k], H=Hs[k],
                                                  H_centroid=Hc[k], extras=extras[k]))
        poses = np.column_stack([P[k], HD[k], V[k]])
        recorder.agents_sample(t[k], poses, S[k], M[k])
    if write_npz:
        recorder.event(float(t[-1]), "stop", status="completed", reason="stop_time")
        recorder.finish(summary, artifacts)
    else:
        recorder.flush()            # killed: the CSV files up to the last flush, nothing else
    if truncate_csv:
        with open(path / "agents.csv", "a") as f:
            f.write(f"{t[-1] + h:.6g},0,{kinds[0]},1.0,2.")       # a row cut off mid-write
    return path


def test_fixture_is_a_run_directory(tmp_path):
    run = make_run_dir(tmp_path / "r", n=5, steps=10)
    for name in ("scenario.yaml", "summary.json", "events.jsonl", "agents.csv", "outer.csv", "timeseries.npz"):
        assert (run / name).stat().st_size > 0
    z = np.load(run / "timeseries.npz")
    assert z["positions"].shape == (11, 5, 2) and z["H"].shape == (11,)
    assert z["H_centroid"][-1] <= z["H_centroid"][0]
