# exit: 2
# error: network.range: is how far agents hear each other; a centralised master has no position (use control.architecture: decentralised for limited-range cells)
# note: a centralised master hears every agent through the network's delay and loss, at any distance
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
network: {delay: 0.1, range: 3}
