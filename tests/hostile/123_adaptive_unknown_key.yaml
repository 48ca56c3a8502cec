# exit: 2
# error: adaptive.gama_a: unknown key; did you mean 'gamma_a'?
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[2, 2], [8, 8]], weights: [10, 0.5], sigma: 1.8}
adaptive: {gama_a: 20}
