# exit: 2
# error: nonconvex.partition: expected one of euclidean, geodesic, got 'voronoi'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
nonconvex: {partition: voronoi}
