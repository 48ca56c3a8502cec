# exit: 2
# error: transport.key_prefix: expected chunks separated by single '/'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {key_prefix: ''}
