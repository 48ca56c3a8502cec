# exit: 2
# error: region.exterior.1: expected a point [x, y], got [10, 0, 3] (list)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 0, 3], [10, 10]]}
