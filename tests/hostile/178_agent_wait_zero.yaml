# exit: 2
# error: --wait: expected a positive number of seconds
# args: agent --scenario {file} --id 0 --connect tcp/127.0.0.1:9 --wait 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
