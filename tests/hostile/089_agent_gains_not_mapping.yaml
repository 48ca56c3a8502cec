# exit: 2
# error: agents.0.gains: expected a mapping, got [6] (list)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    gains: [6]
