# exit: 2
# error: network.range: must be positive, got 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
network: {range: 0}
