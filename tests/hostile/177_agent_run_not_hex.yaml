# exit: 2
# error: --run: expected a run id of hex digits, got 'xyz'
# args: agent --scenario {file} --id 0 --connect tcp/127.0.0.1:9 --run xyz
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
