# exit: 2
# error: region.holes: holes do not fit inside the exterior
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {exterior: [[0, 0], [10, 0], [10, 10], [0, 10]], holes: [[[12, 1], [14, 1], [14, 3]]]}
