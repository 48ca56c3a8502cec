# exit: 2
# error: agents.0.headings: has 3 entries for count 2
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    headings: [0, 0, 0]
