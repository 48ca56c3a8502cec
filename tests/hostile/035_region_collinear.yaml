# exit: 2
# error: region.exterior: polygon
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [5, 0], [10, 0]]}
