# exit: 2
# error: region.exterior: polygon is not simple: self-intersection at (5, 5)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 10], [10, 0], [0, 10]]}
