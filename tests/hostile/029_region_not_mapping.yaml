# exit: 2
# error: region: expected a mapping, got 'square' (str)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: square
