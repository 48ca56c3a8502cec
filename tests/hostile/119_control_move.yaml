# exit: 2
# error: control.move: expected one of dynamics, jump, got 'teleport'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {move: teleport}
