"""A small synthetic run directory in the DESIGN.md format, made with numpy alone (raster Lloyd
dynamics), so the viz tests do not depend on the co-simulation. Tests on real runs are in
test_viz_real.py."""

import json
from pathlib import Path

import numpy as np
import yaml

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
    (path / "scenario.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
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
    arrays = dict(t=t, positions=P, headings=HD, velocities=V, setpoints=S, masses=M, outer_t=t.copy(),
                  H=np.asarray(Hs), H_centroid=np.asarray(Hc), centroids=C, ids=ids, kinds=kinds.astype("U"))
    outer_cols = ["t", "H", "H_centroid"]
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
        arrays.update(a_hat=a_hat, a_true=a_true, param_error=err)
        outer_cols.append("param_error")
        summary.update(parameter_error_initial=float(err[0]), parameter_error_final=float(err[-1]))
        np.savez(path / "final_estimates.npz", a_hat=a_hat[-1], centers=np.asarray(CENTERS), sigma=1.8)
    if nonconvex:
        d = outside_distance(P, region)
        arrays["outside_distance"] = d
        summary.update(time_outside=float((d[:-1] > 0).sum() * h), max_excursion=float(d.max()))
    with open(path / "agents.csv", "w") as f:
        f.write("t,id,kind,x,y,heading,vx,vy,x_ref,y_ref,mass\n")
        for k in range(steps + 1):
            for i in ids:
                f.write(f"{t[k]:.6g},{i},{kinds[i]},{P[k,i,0]:.9g},{P[k,i,1]:.9g},{HD[k,i]:.9g},"
                        f"{V[k,i,0]:.9g},{V[k,i,1]:.9g},{S[k,i,0]:.9g},{S[k,i,1]:.9g},{M[k,i]:.9g}\n")
        if truncate_csv:
            f.write(f"{t[-1] + h:.6g},0,{kinds[0]},1.0,2.")       # a row cut off mid-write
    with open(path / "outer.csv", "w") as f:
        f.write(",".join(outer_cols) + "\n")
        for k in range(steps + 1):
            f.write(",".join(f"{arrays[c][k]:.12g}" for c in outer_cols) + "\n")
    with open(path / "events.jsonl", "w") as f:
        f.write(json.dumps({"t": 0.0, "event": "start", "agents": n}) + "\n")
        f.write(json.dumps({"t": float(t[-1]), "event": "stop", "reason": "stop_time"}) + "\n")
    if write_npz:
        np.savez(path / "timeseries.npz", **arrays)
        (path / "summary.json").write_text(json.dumps(summary, indent=2))
    return path


def test_fixture_is_a_run_directory(tmp_path):
    run = make_run_dir(tmp_path / "r", n=5, steps=10)
    for name in ("scenario.yaml", "summary.json", "events.jsonl", "agents.csv", "outer.csv", "timeseries.npz"):
        assert (run / name).stat().st_size > 0
    z = np.load(run / "timeseries.npz")
    assert z["positions"].shape == (11, 5, 2) and z["H"].shape == (11,)
    assert z["H_centroid"][-1] <= z["H_centroid"][0]
