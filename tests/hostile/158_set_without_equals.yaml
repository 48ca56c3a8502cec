# exit: 2
# error: --set timing.stop_time: expected KEY.PATH=VALUE
# args: run {file} --out {tmp}/run --set timing.stop_time
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
