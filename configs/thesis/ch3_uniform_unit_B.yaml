# Thesis section 3.4.2.2, Experiment 2 setting B: uniform density, unit-square start,
# unicycles on the 5 start points farthest from the region boundary (points [10, 11, 13, 14, 15]; boundary
# distances 0.1-0.3); the other points in index order go to singles, then doubles.
# Thesis (grid Lloyd, H_centroid): 7.7648 -> 0.57366.
# Unit-square start (docs/thesis.md): point i = (0.1 (i mod 4), 0.1 floor(i / sqrt 15)), i = 1..15.
name: ch3_uniform_unit_B
region: {preset: square}       # Q = [0, 10]^2
density:
  kind: uniform               # eq. (3.15): phi = 1 / area(Q)
  normalise: true
agents:                       # agents 1-5 single, 6-10 double, 11-15 unicycle (section 3.4); gains Table 3.1
  - kind: single_integrator
    positions: [[0.1, 0], [0.2, 0], [0.3, 0], [0, 0.1], [0.1, 0.1]]
    gains: {k: 6}
  - kind: double_integrator
    positions: [[0.2, 0.1], [0.3, 0.1], [0, 0.2], [0.1, 0.2], [0, 0.3]]
    gains: {k1: 3, k2: 2}
  - kind: unicycle
    positions: [[0.2, 0.2], [0.3, 0.2], [0.1, 0.3], [0.2, 0.3], [0.3, 0.3]]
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
