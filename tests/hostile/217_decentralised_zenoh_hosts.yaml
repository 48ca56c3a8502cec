# exit: 2
# error: transport.processes: decentralised zenoh runs take one agent per process
# note: a process hosting several agents answers with one POSES and has no place for their reports
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
control: {architecture: decentralised}
transport: {kind: zenoh, processes: per-core}
