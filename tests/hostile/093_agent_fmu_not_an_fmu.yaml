# exit: 2
# error: agents.0.fmu
# args: run {file} --out {tmp}/run --set agents.0.fmu={file}
# note: the FMU named is this YAML file, not a zip
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
