# exit: 2
# error: directory is not empty and is not a hetcov run
# args: run {file} --out {here}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
