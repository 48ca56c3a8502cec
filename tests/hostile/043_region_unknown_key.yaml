# exit: 2
# error: region.hole: unknown key; did you mean 'holes'?
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {hole: []}
