# Thesis section 5.3.2, Experiment 2: as ch5_nonconvex (notch, unit-square start, same team), with
# the centroids computed under the modified density phi' = phi + d exp(-c t) D(q) (eq. 5.6),
# D = exact distance to the boundary of Q, d = 2, c = 0.5 (Table 5.1), t in seconds
# (`clock: iterations` counts outer steps, as the thesis code did with its 10 Lloyd iterations).
# Costs (H, H_centroid, cost_final) are under the true phi over Q only.
name: ch5_nonconvex_heuristic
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
  heuristic: {d: 2052.24, c: 0.5, clock: seconds}   # Table 5.1 in our units (see the comment above)
  partition: euclidean
