# exit: 2
# error: agents.0.fmu: no such file:
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    fmu: no_such_model.fmu
