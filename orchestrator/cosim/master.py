"""The co-simulation master.

Every `comm_step` the transport advances all agent FMUs by one step with their inputs held; every
`outer_period` the outer controller recomputes cells, masses, centroids, costs and setpoints.
The run stops at `stop_time`, when converged, on Ctrl-C, SIGTERM or SIGHUP (status `interrupted`,
the signal in `summary["signal"]`) or on a fault; the run directory is complete up to that point in
every case. Every agent the transport lost, joined or refused is in events.jsonl and the summary,
also when the run ended in the step that found the loss.
"""

import time

import numpy as np

from hetcov.contracts import step_count
from hetcov.control.factory import make_controller
from hetcov.errors import HetcovError, RunFault
from hetcov.results.rundir import RunRecorder
from hetcov.transport.factory import make_transport

from .paced import is_paced_team, run_paced
from .signals import Interrupted, StopSignals as _StopSignals


class _Clock:
    """Wall time spent per part of the loop."""

    def __init__(self):
        self.parts = {"start_s": 0.0, "geometry_s": 0.0, "fmu_s": 0.0, "bookkeeping_s": 0.0,
                      "output_s": 0.0}

    def add(self, part, start):
        now = time.perf_counter()
        self.parts[part] += now - start
        return now


def converged(decision, poses, alive, tolerance, rest_tolerance):
    """Every live agent within `tolerance` of its centroid and slower than `rest_tolerance`;
    never with tolerance 0 (run to stop_time)."""
    live = alive & np.isfinite(decision.centroids[:, 0])
    if tolerance <= 0 or not live.any():
        return False
    gap = np.linalg.norm(poses[live, :2] - decision.centroids[live], axis=1)
    speed = np.linalg.norm(poses[live, 3:5], axis=1)
    return bool(np.all(gap <= tolerance) and np.all(speed <= rest_tolerance))


def diverged_agents(poses, alive, region):
    """Ids (row indices) of live agents whose pose is not finite or absurdly far from the region."""
    xmin, ymin, xmax, ymax = region.bounds
    reach = 1e3 * max(xmax - xmin, ymax - ymin)
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    with np.errstate(invalid="ignore", over="ignore"):
        bad = ~np.isfinite(poses).all(axis=1) | (np.abs(poses[:, :2] - centre).max(axis=1) > reach)
    return np.flatnonzero(bad & alive)


class _Membership:
    """Agents lost, joined and refused, taken from the transport's statistics (the one record of
    them): each entry becomes an event and a summary entry exactly once."""

    def __init__(self, transport, recorder, row_of):
        self.stats = getattr(transport, "stats", {})
        self.own = "agents_lost" not in self.stats      # a transport that reports losses per step only
        if self.own:
            self.stats = {"agents_lost": []}
        self.recorder, self.row_of = recorder, row_of
        self.seen = {"agents_lost": 0, "agents_joined": 0, "agents_refused": 0}
        self.lost, self.joined, self.refused = [], [], []

    def update(self, t, alive, step_lost=()):
        """Record what is new; marks newly lost agents dead in `alive` (in place)."""
        if self.own:
            self.stats["agents_lost"] += [{"id": int(i), "time": t} for i in step_lost]
        for name, event in (("agents_lost", "agent_lost"), ("agents_joined", "agent_joined"),
                            ("agents_refused", "agent_refused")):
            entries = self.stats.get(name, [])
            for entry in entries[self.seen[name]:]:
                when = float(entry.get("time", t))
                fields = {k: v for k, v in entry.items() if k not in ("id", "time")}
                self.recorder.event(when, event, id=int(entry["id"]), **fields)
                if name == "agents_lost":
                    self.lost.append({"id": int(entry["id"]), "time": when})
                    alive[self.row_of[int(entry["id"])]] = False
                elif name == "agents_refused":
                    self.refused.append({"id": int(entry["id"]), "time": when,
                                         "reason": entry.get("reason", "")})
                else:
                    self.joined.append({"id": int(entry["id"]), "time": when})
                    alive[self.row_of[int(entry["id"])]] = True
            self.seen[name] = len(entries)


def _diverged(t, poses, alive, scenario):
    bad = diverged_agents(poses, alive, scenario.region)
    if bad.size:
        who = ", ".join(f"{scenario.agents[i].id} ({scenario.agents[i].kind}) at "
                        f"({poses[i, 0]:.3g}, {poses[i, 1]:.3g})" for i in bad[:5])
        return RunFault(f"agents diverged by t={t:.6g}: {who}; is solver_step small enough "
                        f"for the gains?")
    return None


def _outer(controller, t, poses, alive, scenario):
    fault = _diverged(t, poses, alive, scenario)
    if fault is not None:
        raise fault
    try:
        return controller.step(t, poses, alive)
    except Exception as exc:
        fault = _diverged(t, poses, alive, scenario)
        if fault is not None:
            raise fault from exc
        raise RunFault(f"outer controller failed at t={t:.6g}: {type(exc).__name__}: {exc}") from exc


def run(scenario, out_dir=None, progress=False, transport=None, on_step=None, master_loss=None):
    """Run a scenario; returns the summary dict (also written to out_dir/summary.json).
    A paced decentralised zenoh team runs without a barrier (cosim.paced; `master_loss`: seconds
    after which its agents stop without the master, None: they run on).
    `on_step(k, t, poses, decision, alive)`, if given, is called after every communication step is
    recorded (e.g. by a live viewer); it must return at once and must not change its arguments."""
    if is_paced_team(scenario) and transport is None:
        return run_paced(scenario, out_dir, on_step=on_step, master_loss=master_loss, progress=progress)
    wall0 = time.perf_counter()
    timing, control = scenario.timing, scenario.control
    h = float(timing.comm_step)
    n_steps = step_count(float(timing.stop_time), h)
    outer_every = max(1, step_count(float(timing.outer_period), h))
    n = len(scenario.agents)
    ids = [a.id for a in scenario.agents]
    kinds = [a.kind for a in scenario.agents]
    recorder = RunRecorder(out_dir, scenario.resolved, ids, kinds)
    controller = make_controller(scenario)
    if transport is None:
        transport = make_transport(scenario, out_dir)
    if hasattr(controller, "listen"):       # a decentralised team on the bus reports its own steps
        controller.listen(transport.reports)
    clock = _Clock()
    summary = {"name": scenario.name, "status": "running", "reason": "", "agents_lost": []}
    status, reason, stop_signal = "completed", f"reached stop_time {timing.stop_time}", None
    first = decision = user_error = None
    poses = np.asarray(scenario.initial_poses, dtype=float).copy()
    masses_in = np.ones(n)
    alive = np.ones(n, dtype=bool)
    t, done = 0.0, 0
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n_steps, unit="step", desc=scenario.name, leave=False,
                   mininterval=0.25, dynamic_ncols=True)
    recorder.event(0.0, "start", agents=n, steps=n_steps, comm_step=h, outer_every=outer_every)
    members = _Membership(transport, recorder, {i: j for j, i in enumerate(ids)})
    signals = _StopSignals().__enter__()
    try:
        tick = time.perf_counter()
        poses = transport.start(scenario.agents, 0.0)
        if hasattr(transport, "alive"):
            alive = transport.alive()
        members.update(0.0, alive)
        tick = clock.add("start_s", tick)
        pace = timing.pace
        paced_from = time.monotonic()
        for k in range(n_steps + 1):
            if pace is not None:            # real time: the lock-step as before, on the wall clock
                time.sleep(max(0.0, paced_from + k * h / pace - time.monotonic()))
            if k % outer_every == 0 or k == n_steps:
                decision = _outer(controller, t, poses, alive, scenario)
                tick = clock.add("geometry_s", tick)
                first = first or decision
                recorder.outer_sample(t, decision)
                tick = clock.add("output_s", tick)
                masses_in = decision.masses if control.mass_input == "cell" else np.ones(n)
                if converged(decision, poses, alive, timing.tolerance, timing.rest_tolerance):
                    status, reason = "converged", f"every agent within {timing.tolerance} of its centroid and at rest"
                    recorder.agents_sample(t, poses, decision.setpoints, masses_in, alive)
                    if on_step is not None:
                        on_step(k, t, poses, decision, alive)
                    break
            tick = clock.add("bookkeeping_s", tick)
            recorder.agents_sample(t, poses, decision.setpoints, masses_in, alive)
            if on_step is not None:
                on_step(k, t, poses, decision, alive)
            tick = clock.add("output_s", tick)
            if k == n_steps:
                break
            result = transport.step(k, t, h, decision.setpoints, masses_in)
            tick = clock.add("fmu_s", tick)
            done, t = k + 1, (k + 1) * h
            poses, alive = result.poses, result.alive.copy()
            members.update(t, alive, result.lost)
            controller.observe(t, h, poses, alive)
            tick = clock.add("geometry_s", tick)
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        status, reason, stop_signal = "interrupted", f"interrupted by the user (Ctrl-C) at t={t:.6g}", "SIGINT"
    except Interrupted as exc:
        status, reason, stop_signal = "interrupted", f"stopped by {exc} at t={t:.6g}", str(exc)
    except HetcovError as exc:          # bad set-up found by the transport (credentials, endpoints)
        status, reason = "fault", str(exc)
        if first is None:
            user_error = exc
    except RunFault as exc:
        status, reason = "fault", str(exc)
    except Exception as exc:  # an FMU or transport error mid-run: record it, never lose the run
        status, reason = "fault", f"{type(exc).__name__}: {exc}"
    finally:
        if bar is not None:
            bar.close()
        try:
            transport.close()
        except Exception:
            pass
        signals.__exit__()
    members.update(t, alive)
    last = decision
    if decision is not None and recorder.steps_recorded < done + 1:
        recorder.agents_sample(t, poses, decision.setpoints, masses_in, alive)
    if status in ("interrupted", "fault") and first is not None:
        try:
            last = controller.step(t, poses, alive)
        except Exception:
            last = decision
    summary.update({
        "status": status,
        "reason": reason,
        "converged": status == "converged",
        "cost_initial": first.H if first else None,
        "cost_final": last.H if last else None,
        "cost_centroid_initial": first.H_centroid if first else None,
        "cost_centroid_final": last.H_centroid if last else None,
        "sim_time": t,
        "steps": done,
        "outer_steps": recorder.outer_steps_recorded,
        "wall_time_s": time.perf_counter() - wall0,
        "timing_breakdown_s": clock.parts,
        "agents": [{"id": int(i), "kind": kind, "final_position": poses[j, :2].tolist(),
                    "alive": bool(alive[j])} for j, (i, kind) in enumerate(zip(ids, kinds))],
        "agents_lost": members.lost,
        "dropped_messages": int(getattr(transport, "stats", {}).get("dropped_messages", 0)),
    })
    if stop_signal is not None:
        summary["signal"] = stop_signal
    if members.joined:
        summary["agents_joined"] = members.joined
    if members.refused:
        summary["agents_refused"] = members.refused
    stats = getattr(transport, "stats", {})
    for name in ("dropped_by_type", "dropped_by_reason", "resent", "duplicates", "auth", "reports_missing"):
        if name in stats:
            summary.setdefault("transport", {})[name] = stats[name]
    derived = getattr(transport, "stats", {}).get("derived", {})
    for entry in summary["agents"]:
        if derived.get(entry["id"]):
            entry["derived_outputs"] = list(derived[entry["id"]])
    summary.update(controller.summary())
    recorder.event(t, "fault" if status == "fault" else "stop", status=status, reason=reason)
    recorder.finish(summary, controller.artifacts())
    if user_error is not None:
        raise user_error
    return summary
