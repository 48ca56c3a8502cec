# exit: 2
# error: control.architecture: decentralised runs are in-process for now (transport.kind: inprocess)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
transport: {kind: zenoh}
