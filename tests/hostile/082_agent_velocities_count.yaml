# exit: 2
# error: agents.0.velocities: has 1 entries for count 2
agents:
  - kind: double_integrator
    positions: [[1, 1], [2, 2]]
    velocities: [[0, 0]]
