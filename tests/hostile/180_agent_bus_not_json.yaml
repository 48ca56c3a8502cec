# exit: 2
# error: not a hetcov bus.json
# args: agent --scenario {file} --id 0 --bus {file}
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
