# exit: 2
# error: agents.0.positions.1: [10.5, 3.0] is outside the region
agents:
  - kind: single_integrator
    positions: [[1, 1], [10.5, 3]]
