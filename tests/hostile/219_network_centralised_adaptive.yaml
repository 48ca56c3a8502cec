# exit: 2
# error: network: on a centralised run applies to exact Voronoi coverage in a convex region, not adaptive
# note: the centralised estimator would need the sensor readings over the network too
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
density:
  kind: basis
  centers: [[2, 2], [8, 8]]
  sigma: 1.0
  weights: [1, 2]
adaptive: {enabled: true}
network: {loss: 0.1}
