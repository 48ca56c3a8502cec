# exit: 2
# error: control: expected a mapping, got 'jump' (str)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: jump
