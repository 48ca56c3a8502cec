# exit: 2
# error: density.normalise: expected true or false, got 'yes please' (str)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {normalise: yes please}
