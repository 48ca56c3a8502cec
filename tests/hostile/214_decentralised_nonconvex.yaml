# exit: 2
# error: control.architecture: decentralised runs exact Voronoi coverage and its adaptive form in a convex region, not nonconvex
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
nonconvex: {heuristic: true}
