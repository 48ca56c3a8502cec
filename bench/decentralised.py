"""The outer step of one agent of a decentralised team (control.local: its own cell from the poses it
knows) against the centralised step of the whole team (the same function with everyone hearing
everyone), for 15 and 60 agents in the square under bench/outer_step.py's 16-Gaussian mixture. With
unlimited range an agent computes the team's whole diagram (the central cost, once per agent); with a
range (3 m for 15 agents, scaled with the cell size) it needs only its neighbours' limited-range cells.
`error` = max |C - C_ref| / region diameter against the team's cells (limited-range cells of all).

`agent_step` rows time what an agent process of a decentralised zenoh run computes per outer step
(agents.outer.LocalStep.take: the network model on the STATE messages it heard, then its own cell),
against the master's step of a centralised run (EuclideanController.step: the team's cells and costs).
`decentralised_zenoh` rows run the thesis' uniform scenario with 15 and 60 agent processes on
loopback, centralised and decentralised: wall time per communication step (master and agents, start
and closing excluded) and the payload bytes published per step on the run's keys (STEP, POSE, REPORT,
STATE; a tap session subscribed to them counts every sample from the first STEP on, once, repeats
included; zenoh's own framing and the start before the first STEP are not counted). A STATE message is delivered to
every other agent: `state_delivered_bytes` is its published bytes times n - 1."""

import tempfile
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml

from hetcov.bench.common import median_ms, row
from hetcov.bench.outer_step import scene
from hetcov.bench.runner import table
from hetcov.agents.outer import LocalStep, Plan
from hetcov.control.euclidean import EuclideanController
from hetcov.control.hearing import Perfect
from hetcov.control.local import local_cells
from hetcov.density import Uniform
from hetcov.density.base import cell_moments
from hetcov.geometry.limited import limited_voronoi_cells

SIZES = (15, 60)


def run(quick=False):
    return step_rows(quick) + agent_rows(scene()[0], 3 if quick else 7) + zenoh_rows(quick)


def step_rows(quick=False):
    region, dens = scene()
    d = dens["mixture16"]
    repeat = 3 if quick else 7
    rows = []
    rng = np.random.default_rng(7)
    for n in SIZES:
        p = np.zeros((n, 5))
        p[:, :2] = rng.uniform(0.5, 9.5, (n, 2))
        everyone = np.ones(n, bool)
        net = Perfect()
        net.send(0, 0.0, p, everyone)
        views = net.views(0.0)
        central = local_cells(views, everyone, region, d)
        t = median_ms(lambda: local_cells(views, everyone, region, d), repeat=repeat)
        rows.append(row("decentralised_step", n, "central: the team's step", t, 0.0))
        me = np.zeros(n, bool)
        me[0] = True
        one = local_cells(views, me, region, d)
        err = float(np.abs(one.centroid[0] - central.centroid[0]).max()) / region.diameter
        t = median_ms(lambda: local_cells(views, me, region, d), repeat=repeat)
        rows.append(row("decentralised_step", n, "one agent, unlimited range", t, err))
        r = 1.5 * np.sqrt(15 / n)                                    # range 2r: 3 m for 15 agents
        ref = cell_moments(d, limited_voronoi_cells(p[:, :2], region, r)).centroid
        heard = np.linalg.norm(p[:, :2] - p[0, :2], axis=1) <= 2 * r
        one = local_cells(views, me, region, d, r)
        err = float(np.abs(one.centroid[0] - ref[0]).max()) / region.diameter
        t = median_ms(lambda: local_cells(views, me, region, d, r), repeat=repeat)
        rows.append(row("decentralised_step", n, f"one agent, range {2 * r:.2g} m ({heard.sum() - 1} heard)",
                        t, err))
    return rows


def agent_rows(region, repeat):
    """One agent process's outer step (network model + own cell) against the master's central step."""
    rows, rng = [], np.random.default_rng(7)
    density = Uniform().normalised(region)
    net = SimpleNamespace(delay=0.0, jitter=0.0, loss=0.0, range=None, max_age=1.0, seed=0)
    for n in SIZES:
        p = np.zeros((n, 5))
        p[:, :2] = rng.uniform(0.5, 9.5, (n, 2))
        everyone = np.ones(n, bool)
        central = EuclideanController(region, density)
        t = median_ms(lambda: central.step(0.0, p, everyone), repeat=repeat)
        rows.append(row("agent_step", n, "master's central step (uniform)", t))
        plan = Plan(n, region, density, net, 0.05, 1, 10 ** 9, "one", None)
        agent = LocalStep(plan, 0)
        heard = {j: (p[j], np.zeros(0)) for j in range(1, n)}
        k = iter(range(10 ** 9))
        ref = central.step(0.0, p, everyone).centroids[0]
        values = agent.take(next(k), 0.0, p[0], heard)[0]
        err = float(np.abs(np.array(values[3:5]) - ref).max()) / region.diameter
        t = median_ms(lambda: agent.take(next(k), 0.0, p[0], heard), repeat=repeat)
        rows.append(row("agent_step", n, "one agent process's step", t, err))
    return rows


CONFIG = Path(__file__).resolve().parent.parent / "configs" / "thesis" / "ch3_uniform_random.yaml"


def _scenario(directory, n, steps):
    """The thesis' uniform scenario with n agents of the three kinds at seeded random starts."""
    data = yaml.safe_load(CONFIG.read_text())
    rng = np.random.default_rng(n)
    groups = [g for g in data["agents"]]
    per = np.array_split(np.arange(n), len(groups))
    for g, ids in zip(groups, per):
        g["positions"] = rng.uniform(0.5, 9.5, (len(ids), 2)).round(4).tolist()
        for key in ("headings", "count"):
            if key in g:
                g[key] = [0.0] * len(ids) if key == "headings" else len(ids)
    data["timing"].update(stop_time=round(steps * data["timing"]["comm_step"], 9), tolerance=0)
    data.pop("output", None)
    path = Path(directory) / f"bench{n}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


class _Tap:
    """A client session on the master's endpoint counting the payload bytes of every sample under
    the key prefix from the first STEP on, by the key's kind (step, to, pose, state)."""

    def __init__(self, endpoint, prefix):
        self.bytes, self.count, self.stepping = {}, {}, False
        self._lock, self._stop = threading.Lock(), threading.Event()
        self._thread = threading.Thread(target=self._open, args=(endpoint, prefix), daemon=True)
        self.session = self.sub = None
        self._thread.start()

    def _open(self, endpoint, prefix):
        import zenoh

        from hetcov.agents import bus
        while not self._stop.is_set():
            try:
                self.session = zenoh.open(bus.make_config("client", connect=[endpoint]))
                break
            except Exception:
                time.sleep(0.05)
        if self.session is not None:
            self.sub = self.session.declare_subscriber(f"{prefix}/**", bus.callback(self._on))

    def _on(self, sample):
        kind = str(sample.key_expr).split("/")[2]
        size = len(sample.payload.to_bytes())
        with self._lock:
            if kind == "step":
                self.stepping = True
            if not self.stepping:
                return                      # the start (INIT, READY, the first REPORT and STATE)
            self.bytes[kind] = self.bytes.get(kind, 0) + size
            self.count[kind] = self.count.get(kind, 0) + 1

    def close(self):
        self._stop.set()
        self._thread.join(5)
        if self.session is not None:
            self.sub.undeclare()
            self.session.close()


def zenoh_run(n, steps, architecture):
    from hetcov.agents import bus
    from hetcov.cosim.master import run as run_scenario
    from hetcov.scenario import load_scenario
    with tempfile.TemporaryDirectory() as tmp:
        endpoint = bus.free_endpoint()
        sc = load_scenario(_scenario(tmp, n, steps), [
            f"control.architecture={architecture}", "transport.kind=zenoh", f"transport.listen={endpoint}",
            "transport.timeout=5", "transport.start_timeout=300"], output_dir=Path(tmp) / "run")
        tap = _Tap(endpoint, "hetcov")
        try:
            summary = run_scenario(sc, Path(tmp) / "run")
        finally:
            tap.close()
    parts = summary["timing_breakdown_s"]
    loop = sum(parts[key] for key in ("geometry_s", "fmu_s", "bookkeeping_s", "output_s"))
    per_step = loop / max(1, summary["steps"])
    return summary, per_step * 1e3, tap


def zenoh_rows(quick=False, sizes=SIZES):
    rows = []
    for n in sizes:
        steps = (20 if quick else 60) if n == 15 else (10 if quick else 30)
        for architecture in ("centralised", "decentralised"):
            summary, ms, tap = zenoh_run(n, steps, architecture)
            k = max(1, summary["steps"])
            published = {kind: tap.bytes.get(kind, 0) / k for kind in ("step", "pose", "state")}
            rows.append(row("decentralised_zenoh", n, f"{architecture}: ms per comm step", ms,
                            steps=summary["steps"], status=summary["status"],
                            agents_lost=len(summary["agents_lost"]),
                            dropped_messages=summary["dropped_messages"]))
            rows.append(row("decentralised_zenoh", n, f"{architecture}: payload bytes per step",
                            float(sum(published.values())), unit="bytes",
                            **{f"{kind}_bytes": v for kind, v in published.items()},
                            state_delivered_bytes=published["state"] * (n - 1),
                            totals={kind: tap.bytes.get(kind, 0) for kind in ("step", "pose", "state")}))
    return rows


if __name__ == "__main__":
    print(table(run()))
