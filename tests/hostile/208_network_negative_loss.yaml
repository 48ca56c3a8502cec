# exit: 2
# error: network.loss: must be non-negative, got -0.1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
network: {loss: -0.1}
