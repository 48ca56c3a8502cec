# exit: 2
# error: argument --id: invalid int value: 'three'
# args: agent --scenario {file} --id three --connect tcp/127.0.0.1:9
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
