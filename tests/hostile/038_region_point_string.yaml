# exit: 2
# error: region.exterior.2: expected a point [x, y], got ['a', 'b'] (list)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 0], [a, b]]}
