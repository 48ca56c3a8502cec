# Heterogeneous sensing after Pimenta, Kumar, Mesquita and Pereira (2008): every agent's cell is its
# power cell with weight r_i^2 (r_i its sensing radius), the cost is
# H_P = 1/2 sum_i int_{P_i} (|q - p_i|^2 - r_i^2) phi, and agents with a wider footprint take larger
# cells (docs/partitions.md). The thesis team at its random start, over the bimodal density.
name: sensing_radii
region: {preset: square}
density:
  kind: gaussian_mixture
  components:
    - {weight: 1.0, mean: [2.5, 2.5], sigma: 1.6}
    - {weight: 1.0, mean: [7.5, 7.0], sigma: 1.2}
agents:
  - kind: single_integrator
    positions: [[0.3, 8.6], [9.2, 8.9], [7, 0.2], [1.9, 0.6], [8.7, 1.5]]
    capability: {sensing_radius: 1.6}     # a wide camera
  - kind: double_integrator
    positions: [[4.2, 7.2], [2.3, 6.7], [1.6, 3.5], [7.4, 1.7], [0.7, 7.9]]
    capability: {sensing_radius: 1.0}
  - kind: unicycle
    positions: [[3.8, 6.1], [9.4, 0.2], [2.9, 4.7], [4.4, 8.7], [3.2, 4.5]]
    headings: [0, 0, 0, 0, 0]
    controller: polar
    capability: {sensing_radius: 0.5}     # a short-range sensor
timing:
  comm_step: 0.05
  outer_period: 0.05
  solver_step: 0.01
  stop_time: 120
  tolerance: 1.0e-2
  rest_tolerance: 1.0e-2
control:
  mass_input: one             # as the thesis' Simulink double integrator
  partition: power
