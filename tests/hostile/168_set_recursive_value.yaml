# exit: 2
# error: recursive structure
# args: run {file} --out {tmp}/run --set 'name=&a [*a]'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
