# exit: 2
# error: transport.config: no such file:
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {config: no_such_zenoh.json5}
