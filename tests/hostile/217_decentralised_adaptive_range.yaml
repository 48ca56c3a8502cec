# exit: 2
# error: network.range: adaptive decentralised runs need unlimited range
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[5, 5]], sigma: 1, weights: [1]}
adaptive: {enabled: true, a_min: 0.1}
control: {architecture: decentralised}
network: {range: 3}
