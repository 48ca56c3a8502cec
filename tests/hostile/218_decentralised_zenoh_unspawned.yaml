# exit: 2
# error: transport.spawn: decentralised zenoh runs spawn their agents
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
transport: {kind: zenoh, spawn: false}
