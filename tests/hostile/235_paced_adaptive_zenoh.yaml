# exit: 2
# error: timing.pace: a paced zenoh team runs exact Voronoi coverage, not adaptive
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density: {kind: basis, centers: [[1, 1]], sigma: 0.5, weights: [1.0]}
adaptive: {enabled: true}
timing: {pace: 1.0}
control: {architecture: decentralised}
transport: {kind: zenoh, connect: [tcp/127.0.0.1:7447]}
