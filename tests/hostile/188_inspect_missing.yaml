# exit: 2
# error: no_such.fmu
# args: fmus inspect {here}/no_such.fmu
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
