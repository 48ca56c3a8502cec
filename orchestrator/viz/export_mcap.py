"""Export a run as an MCAP file with Foxglove's well-known schemas (protobuf), so that it opens in
Foxglove (3D, Plot, Log panels) and any MCAP reader. Log times are the run's simulation times.

    /agents/poses      foxglove.PosesInFrame   every step: one pose per agent (id order), heading as
                                               a rotation about z
    /agents/setpoints  foxglove.PosesInFrame   every step: each agent's setpoint
    /agents/state      JSON hetcov.AgentState  every step: ids, kinds, alive, mass input
    /scene/agents      foxglove.SceneUpdate    every step: an arrow per agent, coloured by kind
                                               (grey once lost)
    /scene/cells       foxglove.SceneUpdate    every outer step: the cell boundaries (line list)
    /scene/region      foxglove.SceneUpdate    at t = 0: the region's outline and holes
    /density           foxglove.Grid           at t = 0: the density on a raster (float32 `phi`)
    /costs             JSON hetcov.Costs       every outer step: t, H, H_centroid and the controller's
                                               scalars (param_error, time_outside, ...)
    /events            foxglove.Log            the run's events (start, agent lost, stop, fault)

Writing needs foxglove-sdk (`pip install 'hetcov[mcap]'`); reading back needs only `mcap` and
`mcap-protobuf-support`.
"""

import json
import math
from pathlib import Path

import numpy as np

from hetcov.errors import HetcovError

from . import style
from .fields import density_field
from .outlines import outlines_for

FRAME = "world"
GRID_RES = 100
KIND_RGB = {"single_integrator": (0.12, 0.47, 0.71), "double_integrator": (1.0, 0.5, 0.05),
            "unicycle": (0.17, 0.63, 0.17)}
OTHER_RGB = (0.58, 0.4, 0.74)
LOST_RGB = (0.6, 0.6, 0.6)

COSTS_SCHEMA = {"title": "hetcov.Costs", "type": "object",
                "properties": {"t": {"type": "number"}, "H": {"type": "number"},
                               "H_centroid": {"type": "number"}},
                "additionalProperties": {"type": ["number", "null"]}}
STATE_SCHEMA = {"title": "hetcov.AgentState", "type": "object",
                "properties": {"t": {"type": "number"},
                               "ids": {"type": "array", "items": {"type": "integer"}},
                               "kinds": {"type": "array", "items": {"type": "string"}},
                               "alive": {"type": "array", "items": {"type": "boolean"}},
                               "mass": {"type": "array", "items": {"type": ["number", "null"]}}}}


def _ns(t):
    return int(round(float(t) * 1e9))


def _finite(v):
    v = float(v)
    return v if math.isfinite(v) else None


def heading_quaternion(heading):
    """(x, y, z, w) of a rotation by `heading` about z."""
    return 0.0, 0.0, math.sin(0.5 * heading), math.cos(0.5 * heading)


def write_mcap(run, out, progress=False):
    """Write `run` (a RunData) to the MCAP file `out`."""
    try:
        import foxglove                                   # optional: the `mcap` extra
        from foxglove import channels as fc, messages as fm
    except ImportError:
        raise HetcovError("export --format mcap needs foxglove-sdk: pip install 'hetcov[mcap]'") from None
    out = Path(out)
    ctx = foxglove.Context()                              # own context: no channels shared with others
    K, n = run.positions.shape[:2]
    ids = [int(i) for i in run.ids]
    kinds = [str(k) for k in run.kinds]

    def stamp(t):
        ns = _ns(t)
        return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

    def vec(x, y, z=0.0):
        return fm.Vector3(x=float(x), y=float(y), z=z)

    def point(x, y, z=0.0):
        return fm.Point3(x=float(x), y=float(y), z=z)

    def pose(x, y, heading=0.0):
        qx, qy, qz, qw = heading_quaternion(float(heading))
        return fm.Pose(position=vec(x, y), orientation=fm.Quaternion(x=qx, y=qy, z=qz, w=qw))

    def color(rgb, a=1.0):
        return fm.Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)

    identity = pose(0.0, 0.0)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=K + len(run.outer_t), unit="step", desc=f"mcap {run.name}", leave=False,
                   mininterval=0.25)
    with foxglove.open_mcap(str(out), allow_overwrite=True, context=ctx):
        poses_ch = fc.PosesInFrameChannel("/agents/poses", context=ctx)
        setpoints_ch = fc.PosesInFrameChannel("/agents/setpoints", context=ctx)
        state_ch = foxglove.Channel("/agents/state", schema=STATE_SCHEMA, context=ctx)
        agents_ch = fc.SceneUpdateChannel("/scene/agents", context=ctx)
        cells_ch = fc.SceneUpdateChannel("/scene/cells", context=ctx)
        region_ch = fc.SceneUpdateChannel("/scene/region", context=ctx)
        grid_ch = fc.GridChannel("/density", context=ctx)
        costs_ch = foxglove.Channel("/costs", schema=COSTS_SCHEMA, context=ctx)
        log_ch = fc.LogChannel("/events", context=ctx)

        t0 = float(run.t[0]) if K else 0.0
        region_ch.log(fm.SceneUpdate(entities=[_region_entity(fm, run, stamp(t0), point, identity, color)]),
                      log_time=_ns(t0))
        grid_ch.log(_density_grid(fm, run, stamp(t0), vec), log_time=_ns(t0))

        for k in range(K):
            t, ts = run.t[k], stamp(run.t[k])
            P, hd, sp, alive = run.positions[k], run.headings[k], run.setpoints[k], run.alive[k]
            poses_ch.log(fm.PosesInFrame(timestamp=ts, frame_id=FRAME,
                                         poses=[pose(P[i, 0], P[i, 1], hd[i]) for i in range(n)]),
                         log_time=_ns(t))
            setpoints_ch.log(fm.PosesInFrame(timestamp=ts, frame_id=FRAME,
                                             poses=[pose(sp[i, 0], sp[i, 1]) for i in range(n)]),
                             log_time=_ns(t))
            state_ch.log({"t": float(t), "ids": ids, "kinds": kinds, "alive": [bool(a) for a in alive],
                          "mass": [_finite(m) for m in run.masses[k]]}, log_time=_ns(t))
            arrows = [fm.ArrowPrimitive(pose=pose(P[i, 0], P[i, 1], hd[i]), shaft_length=0.25,
                                        shaft_diameter=0.06, head_length=0.12, head_diameter=0.14,
                                        color=color(KIND_RGB.get(kinds[i], OTHER_RGB) if alive[i]
                                                    else LOST_RGB))
                      for i in range(n)]
            agents_ch.log(fm.SceneUpdate(entities=[fm.SceneEntity(
                timestamp=ts, frame_id=FRAME, id="agents", arrows=arrows)]), log_time=_ns(t))
            if bar is not None:
                bar.update(1)
        for t, lines in cell_outlines(run):
            points = [point(x, y, 0.01) for line in lines for x, y in _segments(line)]
            cells_ch.log(fm.SceneUpdate(entities=[fm.SceneEntity(
                timestamp=stamp(t), frame_id=FRAME, id="cells", lines=[fm.LinePrimitive(
                    type=fm.LinePrimitiveLineType.LineList, pose=identity, thickness=0.03,
                    points=points, color=color((0.15, 0.15, 0.15)))])]), log_time=_ns(t))
            if bar is not None:
                bar.update(1)
        for row in cost_rows(run):
            costs_ch.log(row, log_time=_ns(row["t"]))
        for event in run.events:
            t = float(event.get("t") or 0.0)
            level = fm.LogLevel.Error if event.get("event") == "fault" else \
                fm.LogLevel.Warning if event.get("event") == "agent_lost" else fm.LogLevel.Info
            text = json.dumps({k: v for k, v in event.items() if k != "t"}, sort_keys=True)
            log_ch.log(fm.Log(timestamp=stamp(t), level=level, message=text, name="hetcov"),
                       log_time=_ns(t))
    if bar is not None:
        bar.close()
    return out


def _segments(line):
    """A polyline (P, 2) as the point pairs of a line list."""
    line = np.asarray(line, float).reshape(-1, 2)
    for a, b in zip(line[:-1], line[1:]):
        yield a
        yield b


def cell_outlines(run):
    """(t, polylines) at every outer step: the partition drawn from the positions of that step."""
    outlines = outlines_for(run.scenario, run.region_geometry)
    K = len(run.t)
    h = float((run.scenario.get("timing") or {}).get("comm_step", 0.05))
    steps = np.minimum(np.searchsorted(run.t, np.asarray(run.outer_t, float) - 1e-9 * max(h, 1.0)), K - 1)
    for t, k in zip(run.outer_t, steps):
        yield float(t), outlines(run.positions[k], run.alive[k])


def cost_rows(run):
    """The /costs messages: t, H, H_centroid and every scalar series of the controller."""
    names = [key for key, v in run.extras.items()
             if np.ndim(v) == 1 and len(v) == len(run.outer_t) and np.asarray(v).dtype.kind in "biuf"]
    for j, t in enumerate(run.outer_t):
        row = {"t": float(t), "H": _finite(run.H[j]), "H_centroid": _finite(run.H_centroid[j])}
        row.update((name, _finite(run.extras[name][j])) for name in names)
        yield row


def _region_entity(fm, run, ts, point, identity, color):
    lines = []
    for poly in style.polygons_of(run.region):
        for ring in [poly.exterior, *poly.interiors]:
            pts = [point(x, y, 0.02) for x, y in np.asarray(ring.coords)[:-1]]
            lines.append(fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineLoop, pose=identity,
                                          thickness=0.06, points=pts, color=color((0.0, 0.0, 0.0))))
    return fm.SceneEntity(timestamp=ts, frame_id=FRAME, id="region", lines=lines)


def density_raster(run, res=GRID_RES):
    """The /density grid: values (rows from y min, NaN outside -> 0), corner (x0, y0), cell size."""
    X, Y, Z = density_field(run.density, run.region, res)
    x0, y0 = X[0, 0] - 0.5 * (X[0, 1] - X[0, 0]), Y[0, 0] - 0.5 * (Y[1, 0] - Y[0, 0])
    return np.nan_to_num(Z, nan=0.0).astype(np.float32), (x0, y0), (X[0, 1] - X[0, 0], Y[1, 0] - Y[0, 0])


def _density_grid(fm, run, ts, vec):
    Z, (x0, y0), (dx, dy) = density_raster(run)
    ny, nx = Z.shape
    return fm.Grid(timestamp=ts, frame_id=FRAME,
                   pose=fm.Pose(position=vec(x0, y0, -0.01),
                                orientation=fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                   column_count=nx, cell_size=fm.Vector2(x=float(dx), y=float(dy)),
                   row_stride=4 * nx, cell_stride=4,
                   fields=[fm.PackedElementField(name="phi", offset=0,
                                                 type=fm.PackedElementFieldNumericType.Float32)],
                   data=Z.tobytes())
