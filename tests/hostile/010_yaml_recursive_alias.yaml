# exit: 2
# error: recursive structure
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
name: &loop [*loop]
