# exit: 2
# error: not a run directory (no such directory)
# args: compare {here}/no_such_run
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
