# exit: 2
# error: adaptive: needs density.kind: basis
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
adaptive: {gamma_a: 20}
