# exit: 2
# error: network.max_age: 0.5 s is not above delay + jitter (0.6 s)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
network: {delay: 0.4, jitter: 0.2, max_age: 0.5}
