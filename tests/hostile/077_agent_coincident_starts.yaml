# exit: 2
# error: agents.1.positions.0: [2.0, 2.0] coincides with agents.0.positions.1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
  - kind: unicycle
    positions: [[2, 2]]
