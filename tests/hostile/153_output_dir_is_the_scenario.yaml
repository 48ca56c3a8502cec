# exit: 2
# error: is a file, not a directory
# args: run {file} --set output.dir={file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
