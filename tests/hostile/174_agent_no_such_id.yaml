# exit: 2
# error: has no agent 99 (ids 0..1)
# args: agent --scenario {file} --id 99 --connect tcp/127.0.0.1:9
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
