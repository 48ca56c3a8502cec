# exit: 2
# error: --set agents.-1: 'agents' is a list; expected an index 0..0, got '-1'
# args: run {file} --out {tmp}/run --set agents.-1.count=3
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
