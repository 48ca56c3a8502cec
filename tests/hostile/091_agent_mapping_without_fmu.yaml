# exit: 2
# error: agents.0.mapping: a variable mapping needs 'fmu'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    mapping: {inputs: {x_ref: u}}
