# exit: 2
# error: --set agents.5: index 5 out of range (list has 1 items)
# args: run {file} --out {tmp}/run --set agents.5.count=1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
