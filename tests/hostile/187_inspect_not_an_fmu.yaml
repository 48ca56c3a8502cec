# exit: 2
# error: is not a readable FMU
# args: fmus inspect {file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
