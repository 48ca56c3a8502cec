# exit: 2
# error: region.exterior: a polygon needs at least 3 vertices, got 2
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 0]]}
