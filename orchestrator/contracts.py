"""The contracts between hetcov's parts, in one place. This module imports nothing of hetcov's.

- the agent kinds, their gains and the gains' defaults (thesis Table 3.1); the C models' start values
  are checked against these by a test;
- the FMU variable contract every agent model meets (our FMUs directly, a user's FMU through its
  mapping): inputs, outputs (= the pose layout), parameters, initial state;
- `AgentSpec`, the description of one agent that the scenario produces and every transport and agent
  host consumes;
- the run directory: its files, the CSV columns, the time-series arrays, run statuses and exit codes.
"""

from dataclasses import dataclass
from pathlib import Path

# ---- agent kinds and gains -----------------------------------------------------------------------
SINGLE_INTEGRATOR, DOUBLE_INTEGRATOR, UNICYCLE = "single_integrator", "double_integrator", "unicycle"
KINDS = (SINGLE_INTEGRATOR, DOUBLE_INTEGRATOR, UNICYCLE)

# Thesis Table 3.1. A limit omega_max or v_max of 0 means unlimited.
GAIN_DEFAULTS = {"k": 6.0, "k1": 3.0, "k2": 2.0, "k3": 1.0, "gamma": 3.0, "h": 1.0,
                 "omega_max": 3.141592653589793, "v_max": 0.0}
KIND_GAINS = {
    SINGLE_INTEGRATOR: ("k",),
    DOUBLE_INTEGRATOR: ("k1", "k2"),
    UNICYCLE: ("k3", "gamma", "h", "omega_max", "v_max"),
}
POSITIVE_GAINS = ("k", "k1", "gamma")                  # the others may be 0
CONTROLLERS = {"polar": 0, "projection": 1, "simulink": 2}   # the unicycle's `controller` parameter
DEFAULT_CONTROLLER = "polar"

# `control.agent_models`: the unicycle as the thesis' equations state it (eq. 3.7 with Table 3.1:
# polar law, |omega| <= pi, speed unlimited) or as its Simulink model ran it (the chart's law with
# 2 k3 alpha and alpha unwrapped; the kinematic block's wheel radius 0.1 m and wheel-speed range
# +-pi rad/s, i.e. |v| <= 0.1 pi m/s, and no turn-rate limit). The Simulink values are what a unicycle
# group gets unless it sets the key itself.
AGENT_MODELS = ("equations", "simulink")
DEFAULT_AGENT_MODELS = "equations"
SIMULINK_UNICYCLE = {"controller": "simulink", "omega_max": 0.0, "v_max": 0.1 * 3.141592653589793}

# ---- the FMU variable contract -------------------------------------------------------------------
INPUTS = ("x_ref", "y_ref", "mass")
OUTPUTS = ("x", "y", "heading", "vx", "vy")             # also the pose layout: one row (n, 5)
POSE = {name: i for i, name in enumerate(OUTPUTS)}
INITIAL = ("x0", "y0", "heading0", "vx0", "vy0")        # one per pose column
GAINS = tuple(GAIN_DEFAULTS)
PARAMETERS = GAINS + ("controller", "solver_step")


# ---- each kind's agent split in two: a controller FMU and a plant FMU (systems of FMUs) -------------
# The controller takes the setpoint and the measured state and gives the command (velocity, acceleration,
# or speed and turn rate); the plant integrates the command. Connected as SPLIT_CONNECTIONS says, the
# pair is the kind's agent (the same law and limits: fmus/common/laws.c).
CONTROLLER_MODELS = {kind: f"{kind}_controller" for kind in KINDS}
PLANT_MODELS = {kind: f"{kind}_plant" for kind in KINDS}
MODELS = KINDS + tuple(CONTROLLER_MODELS.values()) + tuple(PLANT_MODELS.values())   # `hetcov fmus build`
_MEASURED = {SINGLE_INTEGRATOR: ("x", "y"), DOUBLE_INTEGRATOR: ("x", "y", "vx", "vy"),
             UNICYCLE: ("x", "y", "phi")}                      # plant output -> controller input, same name
_COMMANDS = {SINGLE_INTEGRATOR: ("vx_cmd", "vy_cmd"), DOUBLE_INTEGRATOR: ("ax_cmd", "ay_cmd"),
             UNICYCLE: ("v_cmd", "omega_cmd")}                 # controller output -> plant input, same name
# how a system of FMUs couples its components (hetcov.agents.system, docs/systems.md)
COUPLINGS = ("gauss-seidel", "jacobi", "model-exchange")
SPLIT_CONNECTIONS = {kind: tuple((f"plant.{n}", f"controller.{n}") for n in _MEASURED[kind])
                     + tuple((f"controller.{n}", f"plant.{n}") for n in _COMMANDS[kind]) for kind in KINDS}


def kind_gains(kind):
    """The default gains of an agent kind: {name: value}."""
    return {name: GAIN_DEFAULTS[name] for name in KIND_GAINS[kind]}


@dataclass(frozen=True)
class AgentSpec:
    """One agent: its id (0..n-1 in scenario order), kind, group index in the scenario, FMU (None:
    ours of its kind), FMU parameters by contract name (gains, controller, initial state,
    solver_step), the variable mapping of a user's FMU or system, and a system of FMUs instead of
    one FMU: {"ssp": path} or {"components": [...], "connections": [...]} (the scenario's keys,
    paths absolute; hetcov.agents.system)."""
    id: int
    kind: str
    group: int
    fmu: Path | None
    parameters: dict
    mapping: dict | None = None
    system: dict | None = None

    def to_dict(self):
        return {"id": self.id, "kind": self.kind, "group": self.group,
                "fmu": None if self.fmu is None else str(self.fmu),
                "parameters": dict(self.parameters), "mapping": self.mapping, "system": self.system}

    @classmethod
    def from_dict(cls, d):
        return cls(int(d["id"]), str(d["kind"]), int(d.get("group", 0)),
                   None if d.get("fmu") is None else Path(d["fmu"]), dict(d.get("parameters") or {}),
                   d.get("mapping"), d.get("system"))

    def start_pose(self):
        """[x, y, heading, vx, vy] from the initial-state parameters."""
        return [float(self.parameters.get(name, 0.0)) for name in INITIAL]


# ---- the zenoh bus: a run's keys are <KEY_PREFIX>/<run id>/... (agents/protocol.py) ----------------
KEY_PREFIX = "hetcov"


def step_count(total, step):
    """How many steps of `step` make `total` (a last partial step does not count)."""
    count = int(round(total / step))
    return count if abs(count * step - total) <= 1e-9 * max(1.0, abs(total)) else int(total // step)


# ---- the run directory ---------------------------------------------------------------------------
SCENARIO_FILE = "scenario.yaml"            # the resolved scenario, every default filled in
SUMMARY_FILE = "summary.json"
EVENTS_FILE = "events.jsonl"
AGENTS_CSV = "agents.csv"                  # every communication step, one row per agent
OUTER_CSV = "outer.csv"                    # every outer step
TIMESERIES_FILE = "timeseries.npz"         # all arrays, written at the end (also after faults)
FINAL_ESTIMATES_FILE = "final_estimates.npz"
EXCURSIONS_FILE = "excursions.npz"
BUS_FILE = "bus.json"                      # zenoh runs, while the run is up
KEY_FILE = "run.key"                       # zenoh runs with a key made for the run: 0600, while up
LOGS_DIR = "logs"                          # zenoh runs: agent<id>.log
PLOTS_DIR = "plots"
EXPORT_DIR = "export"                      # written by `hetcov export`
REPORT_FILE = "report.html"                # written by `hetcov report`
MANIFEST_FILE = "hetcov-files.txt"         # every file hetcov wrote here, one relative path a line
RUN_MARKERS = (MANIFEST_FILE, SCENARIO_FILE, EVENTS_FILE)   # together: "this is a hetcov run"

AGENT_COLUMNS = ("t", "id", "kind", "x", "y", "heading", "vx", "vy", "x_ref", "y_ref", "mass",
                 "alive")                  # alive: 1, or 0 from the step the agent was lost (or
                                           # before it joined); such rows keep the last position and
                                           # heading seen, with vx, vy NaN (unknown)
OUTER_COLUMNS = ("t", "H", "H_centroid")   # followed by the outer controller's scalar extras
STAMPS_CSV = "stamps.csv"                  # paced zenoh teams: every step, one row per agent
STAMP_COLUMNS = ("t", "id", "state", "sent", "received", "lag")   # the pose the master recorded at t:
                                           # its state index, wall-clock send and receive time (s
                                           # after t0), lag = t minus the pose's own time (sim s)
STAMP_SERIES = ("pose_state", "pose_sent", "pose_received", "pose_lag")   # the same, (K, n) arrays

SERIES = ("t", "positions", "headings", "velocities", "setpoints", "masses")     # (K, ...) per step
OUTER_SERIES = ("outer_t", "H", "H_centroid", "centroids")                      # (Ko, ...) per outer step
RUN_ARRAYS = SERIES + OUTER_SERIES + ("ids", "kinds")

EVENTS = ("start", "agent_joined", "agent_lost", "agent_refused", "fault", "stop", "attached")
# attached: a master started again on a running paced team (`hetcov attach`) records from here on;
# its fields `gap_from`, `gap_to` (simulated s) bound the steps nobody recorded
STATUS_EXIT = {"completed": 0, "converged": 0, "interrupted": 130, "fault": 1}
SIGNAL_EXIT = {"SIGINT": 130, "SIGTERM": 143, "SIGHUP": 129}     # 128 + the signal number


def exit_code(summary):
    """The exit code of a run from its summary: by status, and by the signal that interrupted it."""
    if summary.get("status") == "interrupted" and summary.get("signal") in SIGNAL_EXIT:
        return SIGNAL_EXIT[summary["signal"]]
    return STATUS_EXIT.get(summary.get("status"), 1)

# ---- the study directory (hetcov study; written by hetcov.study) ---------------------------------
STUDY_FILE = "study.yaml"                  # the checked study, every default filled, paths absolute
PLAN_CSV = "plan.csv"                      # one row per run: its point, seed, overrides, command
RUNS_LOG = "runs.jsonl"                    # one line per finished run attempt: status, reason, wall time
SESSIONS_LOG = "sessions.jsonl"            # one line per `hetcov study` session
RESULTS_CSV = "results.csv"                # one row per run: axes, status, summary fields
RESULTS_PARQUET = "results.parquet"        # the same, when pyarrow is installed
STATS_CSV = "stats.csv"                    # one row per point and field
FIGURES_DIR = "figures"
STUDY_RUNS_DIR = "runs"                    # runs/<run id>/: ordinary run directories
STUDY_MARKERS = (MANIFEST_FILE, STUDY_FILE)
FINAL_STATUSES = ("completed", "converged", "fault")    # a run with one of these is done
