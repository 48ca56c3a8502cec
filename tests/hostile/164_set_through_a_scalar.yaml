# exit: 2
# error: --set agents.0.kind.x: 'agents.0.kind' is 'single_integrator' (str), not a mapping or list
# args: run {file} --out {tmp}/run --set agents.0.kind.x=1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
