# exit: 2
# error: adaptive.a_hat0: expected a number or a list of 2 non-negative numbers
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[2, 2], [8, 8]], weights: [10, 0.5], sigma: 1.8}
adaptive: {a_hat0: [1, 2, 3]}
