# exit: 2
# error: adaptive.a_min: 1 is above density.weights.1 = 0.5
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[2, 2], [8, 8]], weights: [10, 0.5], sigma: 1.8}
adaptive: {a_min: 1}
