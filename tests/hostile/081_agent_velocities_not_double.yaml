# exit: 2
# error: agents.0.velocities: initial velocities are for double_integrator agents, not single_integrator
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    velocities: [[0, 0], [0, 0]]
