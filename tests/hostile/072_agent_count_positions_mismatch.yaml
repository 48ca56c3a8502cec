# exit: 2
# error: agents.0.positions: has 2 positions for count 3
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    count: 3
