# exit: 2
# error: transport.spawn: expected true or false, got 'no way' (str)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {spawn: no way}
