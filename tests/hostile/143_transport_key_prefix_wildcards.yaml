# exit: 2
# error: transport.key_prefix: must not contain *
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {key_prefix: 'hetcov/**'}
