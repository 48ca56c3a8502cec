# exit: 2
# error: 'agents' is a list; expected an index
# args: run {file} --out {tmp}/run --set agents.first.count=1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
