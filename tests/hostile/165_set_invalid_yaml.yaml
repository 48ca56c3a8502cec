# exit: 2
# error: --set timing.stop_time: value is not valid YAML
# args: run {file} --out {tmp}/run --set timing.stop_time=[1,
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
