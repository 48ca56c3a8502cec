# exit: 2
# error: network.loss: is a probability per message below 1, got 1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
network: {loss: 1}
