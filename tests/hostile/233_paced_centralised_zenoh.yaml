# exit: 2
# error: timing.pace: a paced zenoh run is decentralised
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {pace: 1.0}
transport: {kind: zenoh}
