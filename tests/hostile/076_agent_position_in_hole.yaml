# exit: 2
# error: agents.0.positions.0: [5.0, 5.0] is outside the region
agents:
  - kind: single_integrator
    positions: [[5, 5], [1, 1]]
region: {exterior: [[0, 0], [10, 0], [10, 10], [0, 10]], holes: [[[4, 4], [6, 4], [6, 6], [4, 6]]]}
