# exit: 2
# error: agents.0.headings.1: expected a number (rad), got 'north' (str)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    headings: [0, north]
