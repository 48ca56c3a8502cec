# exit: 2
# error: transport.start_timeout: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {start_timeout: 0}
