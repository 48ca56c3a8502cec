# Thesis section 3.4.1, Experiment 1: uniform density, agents randomly placed.
# Thesis (grid Lloyd, H_centroid): 0.87974 -> 0.57348.
# Random start of the thesis (docs/thesis.md): x, y lists in agent order 1..15.
name: ch3_uniform_random
region: {preset: square}       # Q = [0, 10]^2
density:
  kind: uniform               # eq. (3.15): phi = 1 / area(Q)
  normalise: true
agents:                       # agents 1-5 single, 6-10 double, 11-15 unicycle (section 3.4); gains Table 3.1
  - kind: single_integrator
    positions: [[0.3, 8.6], [9.2, 8.9], [7, 0.2], [1.9, 0.6], [8.7, 1.5]]
    gains: {k: 6}
  - kind: double_integrator
    positions: [[4.2, 7.2], [2.3, 6.7], [1.6, 3.5], [7.4, 1.7], [0.7, 7.9]]
    gains: {k1: 3, k2: 2}
  - kind: unicycle
    positions: [[3.8, 6.1], [9.4, 0.2], [2.9, 4.7], [4.4, 8.7], [3.2, 4.5]]
    headings: [0, 0, 0, 0, 0]
    gains: {k3: 1, gamma: 3, h: 1}   # inner law and limits: control.agent_models below
timing:
  comm_step: 0.05
  outer_period: 0.05          # short outer period: the continuous-time law of the stability proof
  solver_step: 0.01
  stop_time: 120
  tolerance: 1.0e-2           # converged: every agent within 1 cm of its centroid ...
  rest_tolerance: 1.0e-2      # ... and slower than 1 cm/s
control:
  # The thesis' Simulink double integrator used M = 1, under which k1 H + 1/2 sum |v|^2 is not a
  # Lyapunov function; `--set control.mass_input=cell` gives the law of the stability proof (eq. 3.11).
  mass_input: one
  integration: exact
  move: dynamics
  # Unicycles: `equations` = the thesis' polar law (eq. 3.7, Table 3.1: |omega| <= pi, speed free);
  # `simulink` = its Simulink model (chart law 2 k3 alpha, |v| <= 0.1 pi m/s, omega free).
  agent_models: equations
