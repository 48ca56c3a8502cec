# exit: 2
# error: give --connect ENDPOINT or --bus RUN/bus.json
# args: agent --scenario {file} --id 0
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
