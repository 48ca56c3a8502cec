# exit: 2
# error: no such file (the thesis scenarios; see --configs)
# args: reproduce --configs {here}/no_such_folder
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
