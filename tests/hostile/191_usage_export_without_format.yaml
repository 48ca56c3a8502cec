# exit: 2
# error: the following arguments are required: --format
# args: export {file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
