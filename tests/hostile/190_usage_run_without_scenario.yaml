# exit: 2
# error: the following arguments are required: scenario (see `hetcov run --help`)
# args: run
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
