# exit: 2
# error: network: models what agents hear of each other; it needs control.architecture: decentralised
# note: the centralised master hears every pose at once
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
network: {delay: 0.1}
