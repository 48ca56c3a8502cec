# exit: 2
# error: region.preset: expected one of square, notch, L-obstacle, got 'sqare'; did you mean 'square'?
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {preset: sqare}
