# exit: 2
# error: transport.connect: expected a zenoh endpoint like tcp/10.0.0.5:7447
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {connect: 7447}
