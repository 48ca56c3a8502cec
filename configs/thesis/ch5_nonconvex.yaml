# Thesis section 5.3.1, Experiment 1: uniform density on the non-convex "notch" region (docs/regions.md),
# plain Lloyd on Voronoi cells clipped to Q, no heuristic. Some agents leave the region (Fig. 5.3).
# Start: unit square (docs/thesis.md), point i = (0.1 (i mod 4), 0.1 floor(i / sqrt 15)), i = 1..15,
# in the thesis code's order: agents 1-5 single, 6-10 double, 11-15 unicycle (Table 5.1 gains).
# `heuristic: {d: 0}` is phi' = phi: plain clipping, with the excursion metrics (time_outside,
# max_excursion, hole_entries) and cost_geodesic_final in summary.json.
name: ch5_nonconvex
region: {preset: notch}
density: {kind: uniform, normalise: true}
agents:
  - kind: single_integrator
    positions: [[0.1, 0], [0.2, 0], [0.3, 0], [0, 0.1], [0.1, 0.1]]
    gains: {k: 6}
  - kind: double_integrator
    positions: [[0.2, 0.1], [0.3, 0.1], [0, 0.2], [0.1, 0.2], [0.2, 0.2]]
    gains: {k1: 3, k2: 2}
  - kind: unicycle
    positions: [[0.3, 0.2], [0, 0.3], [0.1, 0.3], [0.2, 0.3], [0.3, 0.3]]
    headings: [0, 0, 0, 0, 0]
    gains: {k3: 1, gamma: 3, h: 1}   # inner law and limits: control.agent_models below
timing: {comm_step: 0.05, outer_period: 0.05, solver_step: 0.01, stop_time: 60,
         tolerance: 1.0e-3, rest_tolerance: 1.0e-3}
control:
  mass_input: one             # the thesis' Simulink double integrator (M = 1); the proof needs `cell`
  integration: exact
  move: dynamics
  # Unicycles: `equations` = the thesis' polar law (eq. 3.7, Table 3.1: |omega| <= pi, speed free);
  # `simulink` = its Simulink model (chart law 2 k3 alpha, |v| <= 0.1 pi m/s, omega free).
  agent_models: equations
nonconvex:
  heuristic: {d: 0}
  partition: euclidean
