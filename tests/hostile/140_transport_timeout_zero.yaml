# exit: 2
# error: transport.timeout: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {timeout: 0}
