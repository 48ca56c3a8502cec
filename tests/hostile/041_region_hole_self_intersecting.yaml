# exit: 2
# error: region.holes.0: hole is not a simple polygon: self-intersection
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 0], [10, 10], [0, 10]], holes: [[[4, 4], [6, 6], [6, 4], [4, 6]]]}
