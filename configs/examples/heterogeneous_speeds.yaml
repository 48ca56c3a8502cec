# The thesis team (section 3.4, the random start of ch3_uniform_random) with the unicycles limited to a
# third of the single integrators' speed, partitioned by speed: every agent is given the points it
# reaches first (multiplicatively weighted Voronoi cells with Apollonius-circle boundaries) and the
# team minimises the weighted-time cost H_T = 1/2 sum_i int_{A_i} |q - p_i|^2 / v_i^2 phi
# (docs/partitions.md). Compare with plain Voronoi cells:
#   hetcov run configs/examples/heterogeneous_speeds.yaml --set control.partition=voronoi --out runs/speeds_voronoi
name: heterogeneous_speeds
region: {preset: square}
density: {kind: uniform, normalise: true}
agents:
  - kind: single_integrator
    positions: [[0.3, 8.6], [9.2, 8.9], [7, 0.2], [1.9, 0.6], [8.7, 1.5]]
    gains: {k: 6}
    capability: {speed: 1.0}        # the integrators' FMUs have no speed limit: 1 is their stated speed
  - kind: double_integrator
    positions: [[4.2, 7.2], [2.3, 6.7], [1.6, 3.5], [7.4, 1.7], [0.7, 7.9]]
    gains: {k1: 3, k2: 2}
    capability: {speed: 1.0}
  - kind: unicycle
    positions: [[3.8, 6.1], [9.4, 0.2], [2.9, 4.7], [4.4, 8.7], [3.2, 4.5]]
    headings: [0, 0, 0, 0, 0]
    controller: polar
    gains: {k3: 1, gamma: 3, h: 1, omega_max: 3.141592653589793, v_max: 0.3333333333333333}
    # capability.speed defaults to v_max: a third of the integrators' speed
timing:
  comm_step: 0.05
  outer_period: 0.05
  solver_step: 0.01
  stop_time: 120
  tolerance: 1.0e-2
  rest_tolerance: 1.0e-2
control:
  mass_input: one             # as the thesis' Simulink double integrator
  partition: speed
