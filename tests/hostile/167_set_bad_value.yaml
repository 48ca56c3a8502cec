# exit: 2
# error: timing.stop_time: must be positive, got -1
# args: run {file} --out {tmp}/run --set timing.stop_time=-1
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
