# Thesis section 3.4.4, Experiment 4: bimodal Gaussian density, unit-square start
# (agent i on point i). Thesis (grid Lloyd, H_centroid): 8.8616 -> 0.36073.
# Unit-square start (docs/thesis.md): point i = (0.1 (i mod 4), 0.1 floor(i / sqrt 15)), i = 1..15.
name: ch3_bimodal_unit
region: {preset: square}       # Q = [0, 10]^2
density:                      # Chapter 4 basis density, Table 4.1 (the thesis' code for 3.4.3/3.4.4)
  kind: basis                 # phi = sum_j a_j K_j(q) + constant, then normalised over Q
  sigma: 1.8
  centers: [[1.6666666666666667, 1.6666666666666667], [1.6666666666666667, 5.0], [1.6666666666666667, 8.333333333333334],
            [5.0, 1.6666666666666667], [5.0, 5.0], [5.0, 8.333333333333334],
            [8.333333333333334, 1.6666666666666667], [8.333333333333334, 5.0], [8.333333333333334, 8.333333333333334]]
  weights: [1000, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1000]
  # The thesis' code adds 0.1/10201 per grid node to Gaussians scaled 1/(sqrt(2 pi) sigma); with our
  # K_j = exp(-|q-c_j|^2 / (2 sigma^2)) / (2 pi sigma^2) the same shape needs 0.1/(10201 sqrt(2 pi) 1.8).
  constant: 2.1727e-06
  normalise: true
agents:                       # agents 1-5 single, 6-10 double, 11-15 unicycle (section 3.4); gains Table 3.1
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
