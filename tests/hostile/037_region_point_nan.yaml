# exit: 2
# error: region.exterior.1: expected a point [x, y]
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [.nan, 0], [10, 10]]}
