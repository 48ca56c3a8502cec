# exit: 2
# error: name: expected a string, got 42 (int)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
name: 42
