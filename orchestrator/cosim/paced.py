"""The master of a paced decentralised zenoh team (`timing.pace`; docs/decentralised.md).

The agents step on their own clocks (agents/paced.py); the master never waits for one. It keeps its
own clock, state k half a step after its wall time t0 + k h / pace: it records the latest pose it heard of every agent
(with its send and receive stamps, stamps.csv) and, at outer steps, the costs of those positions
under the true density and what the agents last reported (control.reported, latest reports). The
run directory is written as for every run (CSV files flushed at least once a second), so a master
killed outright leaves it readable up to its last flush; `attach` (from `hetcov attach`) resumes the
record of a running team in the same directory, appending to its files after an `attached` event
that marks the gap.
"""

import time

import numpy as np

from hetcov.contracts import step_count
from hetcov.control.factory import make_controller
from hetcov.errors import HetcovError, RunFault
from hetcov.results.rundir import RunRecorder

from .signals import Interrupted, StopSignals

_RECORD_AFTER = 0.5         # the master records state k this many steps after it is due: the agents'
                            # messages of state k have arrived (or, on a slow link, their latest)
_FINAL_WAIT = 1.0           # seconds the last record waits for every agent's pose of the final state


def is_paced_team(scenario):
    return (scenario.timing.pace is not None and scenario.transport.kind == "zenoh"
            and scenario.control.architecture == "decentralised" and scenario.control.move != "jump")


def _transport(scenario, out_dir, master_loss, attach):
    # zenoh and the agents' geometry load only for distributed runs
    from hetcov.agents.outer import Plan
    from hetcov.transport.paced import PacedTransport
    plan = Plan.from_scenario(scenario, wait=0.5 * float(scenario.transport.timeout))
    plan.master_loss = None if master_loss is None else float(master_loss)
    return PacedTransport(scenario.transport, out_dir, plan, attach=attach)


def run_paced(scenario, out_dir=None, on_step=None, master_loss=None, attach=None, progress=False):
    """Record a paced team until its stop time; returns the summary. `attach`: the bus.json of a
    running team whose record to resume in `out_dir` (None: start the team)."""
    wall0 = time.perf_counter()
    timing = scenario.timing
    h, pace = float(timing.comm_step), float(timing.pace)
    n_steps = step_count(float(timing.stop_time), h)
    outer_every = max(1, step_count(float(timing.outer_period), h))
    n = len(scenario.agents)
    ids = [a.id for a in scenario.agents]
    kinds = [a.kind for a in scenario.agents]
    # attached: the run directory is touched only once the team is joined
    recorder = None if attach is not None else RunRecorder(out_dir, scenario.resolved, ids, kinds)
    controller = make_controller(scenario)
    controller.latest = True                 # the agents' newest reports, whatever their state
    transport = _transport(scenario, out_dir, master_loss, attach)
    controller.listen(transport.reports)
    status, reason, stop_signal, user_error = "completed", f"reached stop_time {timing.stop_time}", None, None
    first = decision = None
    poses = np.asarray(scenario.initial_poses, float).copy()
    alive = np.ones(n, bool)
    t, done, k0, lost_all, joined_all, t0, last_wall = 0.0, 0, 0, [], [], None, None
    if attach is None:
        recorder.event(0.0, "start", agents=n, steps=n_steps, comm_step=h, outer_every=outer_every,
                       pace=pace)
    bar = None
    if progress:
        from tqdm import tqdm                    # only for a terminal
        bar = tqdm(total=n_steps, unit="step", desc=scenario.name, leave=False, mininterval=0.25,
                   dynamic_ncols=True)
    signals = StopSignals().__enter__()
    try:
        poses = transport.start(scenario.agents, 0.0)
        t0 = transport.t0
        if recorder is None:
            recorder = RunRecorder(out_dir, scenario.resolved, ids, kinds, append=True)
        if attach is not None:
            k0 = min(n_steps, max(0, int(np.ceil((time.time() - t0) * pace / h))))
            gap_from = float(attach.get("recorded_to", 0.0))
            recorder.event(k0 * h, "attached", gap_from=gap_from, gap_to=k0 * h, wall=time.time())
        for k in range(k0, n_steps + 1):
            time.sleep(max(0.0, t0 + (k + _RECORD_AFTER) * h / pace - time.time()))
            t = k * h
            if k == n_steps:
                transport.wait_for_state(k, _FINAL_WAIT)
            poses, alive, stamps, lost, joined = transport.sample(k, t)
            for agent_id in joined:
                recorder.event(t, "agent_joined", id=int(agent_id))
                joined_all.append({"id": int(agent_id), "time": t})
            for agent_id in lost:
                entry = next(e for e in reversed(transport.stats["agents_lost"]) if e["id"] == agent_id)
                recorder.event(t, "agent_lost", id=int(agent_id), why=entry.get("why", ""))
                lost_all.append({"id": int(agent_id), "time": t})
            if not alive.any():
                raise RunFault(f"every agent lost by t={t:.6g}")
            if decision is None or k % outer_every == 0 or k == n_steps:
                decision = controller.step(t, poses, alive)
                first = first or decision
                recorder.outer_sample(t, decision)
            recorder.stamps_sample(t, stamps, t0)
            recorder.agents_sample(t, poses, decision.setpoints, decision.masses, alive)
            done, last_wall = k, time.time()
            if bar is not None:
                bar.n = k
                bar.refresh()
            if on_step is not None:
                on_step(k, t, poses, decision, alive)
    except KeyboardInterrupt:
        status, reason, stop_signal = "interrupted", f"interrupted by the user (Ctrl-C) at t={t:.6g}", "SIGINT"
    except Interrupted as exc:
        status, reason, stop_signal = "interrupted", f"stopped by {exc} at t={t:.6g}", str(exc)
    except HetcovError as exc:
        status, reason = "fault", str(exc)
        user_error = exc if first is None else None
    except RunFault as exc:
        status, reason = "fault", str(exc)
    except Exception as exc:  # a transport error mid-run: record it, never lose the run
        status, reason = "fault", f"{type(exc).__name__}: {exc}"
    finally:
        try:
            transport.close()
        except Exception:
            pass
        signals.__exit__()
    if bar is not None:
        bar.close()
    if recorder is None:                # the team was not joined: the run directory stays as it was
        raise user_error or HetcovError(f"attach: {reason}")
    summary = {
        "name": scenario.name, "status": status, "reason": reason, "converged": False,
        "cost_initial": first.H if first else None, "cost_final": decision.H if decision else None,
        "cost_centroid_initial": first.H_centroid if first else None,
        "cost_centroid_final": decision.H_centroid if decision else None,
        "sim_time": t, "steps": done, "outer_steps": recorder.outer_steps_recorded,
        "wall_time_s": time.perf_counter() - wall0, "pace": pace,
        "agents": [{"id": int(i), "kind": kind, "final_position": poses[j, :2].tolist(),
                    "alive": bool(alive[j])} for j, (i, kind) in enumerate(zip(ids, kinds))],
        "agents_lost": lost_all,
        "dropped_messages": int(transport.stats.get("dropped_messages", 0)),
    }
    if last_wall is not None:       # wall time from the first recorded state's due time to the last record
        summary["paced_wall_s"] = last_wall - t0 - (k0 + _RECORD_AFTER) * h / pace
    if joined_all:
        summary["agents_joined"] = joined_all
    if attach is not None:
        summary["attached_at"] = k0 * h
    if stop_signal is not None:
        summary["signal"] = stop_signal
    summary.update(controller.summary())
    recorder.event(t, "fault" if status == "fault" else "stop", status=status, reason=reason)
    recorder.finish(summary, controller.artifacts())
    if user_error is not None:
        raise user_error
    return summary
