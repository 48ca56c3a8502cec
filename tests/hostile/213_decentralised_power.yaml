# exit: 2
# error: control.architecture: decentralised runs exact Voronoi coverage and its adaptive form in a convex region, not control.partition: power
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    capability: {sensing_radius: 1}
control: {architecture: decentralised, partition: power}
