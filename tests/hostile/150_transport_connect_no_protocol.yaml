# exit: 2
# error: transport.connect: expected a zenoh endpoint
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {connect: 'localhost:7447'}
