# exit: 2
# error: control.mass_input: expected one of cell, one, got 'unit'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {mass_input: unit}
