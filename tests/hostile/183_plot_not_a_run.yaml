# exit: 2
# error: not a hetcov run directory (no scenario.yaml)
# args: plot {here}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
