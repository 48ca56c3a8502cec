# Adaptive coverage with consensus between Voronoi neighbours (the bracketed term of the adaptive law,
# the thesis' stated future work): same team, start, density and gains as ch4_adaptive_random. Compare
#   hetcov run configs/thesis/ch3_bimodal_random.yaml    (phi known)
#   hetcov run configs/thesis/ch4_adaptive_random.yaml   (phi learnt, no consensus)
#   hetcov run configs/examples/ch4_adaptive_consensus.yaml
name: ch4_adaptive_consensus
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
agents:                       # the adaptive script's numbering: 1-5 unicycle, 6-10 double, 11-15 single
                              # integrators (thesis random start); gains Table 4.1
  - kind: unicycle
    positions: [[0.3, 8.6], [9.2, 8.9], [7, 0.2], [1.9, 0.6], [8.7, 1.5]]
    headings: [0, 0, 0, 0, 0]
    gains: {k3: 1, gamma: 3, h: 1}   # inner law and limits: control.agent_models below
  - kind: double_integrator
    positions: [[4.2, 7.2], [2.3, 6.7], [1.6, 3.5], [7.4, 1.7], [0.7, 7.9]]
    gains: {k1: 3, k2: 2}
  - kind: single_integrator
    positions: [[3.8, 6.1], [9.4, 0.2], [2.9, 4.7], [4.4, 8.7], [3.2, 4.5]]
    gains: {k: 6}
timing:                       # the thesis' iteration view: 100 outer steps of T = 10 s, each a move to
  comm_step: 0.05             # the (estimated) centroid; the costs of steps 1..100 are at t = 0..990
  outer_period: 10
  solver_step: 0.01
  stop_time: 990
  tolerance: 0                # run all 100 iterations, as the thesis' script does
control:
  # The thesis' Simulink double integrator used M = 1, under which k1 H + 1/2 sum |v|^2 is not a
  # Lyapunov function; `--set control.mass_input=cell` gives the law of the stability proof (eq. 3.11).
  mass_input: one
  integration: exact
  move: dynamics
  # Unicycles: `equations` = the thesis' polar law (eq. 3.7, Table 3.1: |omega| <= pi, speed free);
  # `simulink` = its Simulink model (chart law 2 k3 alpha, |v| <= 0.1 pi m/s, omega free).
  agent_models: equations
adaptive:                     # ch4_adaptive_random's gains (Table 4.1 in hetcov's units) plus consensus
  enabled: true
  estimate_constant: true     # the constant is estimated too: m + 1 = 10 parameters, as in the thesis' code
  memory: instantaneous       # Table 4.1's alpha = 1: Lambda, lambda hold the latest sample only
  gamma_a: 122.22             # gamma_code dA Z / T = 20 x 0.01 x 6111.03 / 10 s
  Gamma: [3.3313e-3, 3.3313e-3, 3.3313e-3, 3.3313e-3, 3.3313e-3, 3.3313e-3, 3.3313e-3, 3.3313e-3,
          3.3313e-3, 1.5725e-8]   # Gamma_code c_j^2 / (dA Z): Gaussians, then the constant
  a_min: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 2.1727e-4]   # weight units; the constant's
                              # weight is density.constant x area (the code's 0.1 per 10201 nodes)
  # a_hat0 defaults to a_min in every component (the thesis' code: a_mat = a_min everywhere)
  weighting: {kind: constant}
  zeta: 30                    # consensus over Voronoi neighbours, l_ij = 1: Gamma zeta = 0.1 /s pulls
                              # neighbours' estimates together within about one 10 s iteration
  noise: {std: 0, seed: 0}
