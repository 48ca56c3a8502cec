# exit: 2
# error: region.holes.0: a hole needs at least 3 vertices, got 2
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 0], [10, 10], [0, 10]], holes: [[[4, 4], [5, 5]]]}
