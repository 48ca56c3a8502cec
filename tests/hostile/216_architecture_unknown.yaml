# exit: 2
# error: control.architecture: expected one of centralised, decentralised, got 'distributed'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: distributed}
