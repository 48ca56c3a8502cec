# exit: 2
# error: timing.stop: unknown key; did you mean 'stop_time'?
# args: run {file} --out {tmp}/run --set timing.stop=3
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
