# Geodesic partition on the "L-obstacle" preset (square minus [0,10/3]x[10/3,5] and [0,2.5]x[5,10],
# docs/regions.md), unit-square start and the Chapter 5 team. Plain clipping on this region:
# `--set 'nonconvex={heuristic: {d: 0}}'` (the thesis heuristic at its code's strength:
# `{heuristic: {d: 2045.78}}`, Table 5.1's d = 2 in hetcov's units on this region).
name: geodesic_L_obstacle
region: {preset: L-obstacle}
density: {kind: uniform, normalise: true}
agents:
  - kind: single_integrator
    positions: [[0.1, 0], [0.2, 0], [0.3, 0], [0, 0.1], [0.1, 0.1]]
    gains: {k: 6}
  - kind: double_integrator
    positions: [[0.2, 0.1], [0.3, 0.1], [0, 0.2], [0.1, 0.2], [0.2, 0.2]]
    gains: {k1: 3, k2: 2}
  - kind: unicycle
    positions: [[0.3, 0.2], [0, 0.3], [0.1, 0.3], [0.2, 0.3], [0.3, 0.3]]
    headings: [0, 0, 0, 0, 0]
    controller: polar
    gains: {k3: 1, gamma: 3, h: 1, omega_max: 3.141592653589793}
timing: {comm_step: 0.05, outer_period: 0.05, solver_step: 0.01, stop_time: 60,
         tolerance: 1.0e-3, rest_tolerance: 1.0e-3}
control: {mass_input: one, integration: exact, move: dynamics}   # thesis Simulink: M = 1
nonconvex:
  partition: geodesic
  resolution: 0.1            # quadrature squares of the geodesic cells (region units)
