# exit: 2
# error: agents.0.heading: unknown key; did you mean 'headings'?
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    heading: [0, 0]
