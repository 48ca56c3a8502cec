# exit: 2
# error: region.holes.0: expected a list of [x, y] points
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 0], [10, 10], [0, 10]], holes: [[1, 2, 3]]}
