# exit: 2
# error: transport.connect: a paced decentralised zenoh team talks through a router
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
timing: {pace: 1.0}
control: {architecture: decentralised}
transport: {kind: zenoh}
