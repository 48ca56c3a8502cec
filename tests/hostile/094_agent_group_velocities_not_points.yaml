# exit: 2
# error: agents.0.velocities.0: expected a point [x, y]
agents:
  - kind: double_integrator
    positions: [[1, 1], [2, 2]]
    velocities: [1, 2]
