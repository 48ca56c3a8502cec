# exit: 2
# error: --key-prefix: must not contain *
# args: agent --scenario {file} --id 0 --connect tcp/127.0.0.1:9 --key-prefix hetcov/*
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
