# exit: 2
# error: transport.kind: expected one of inprocess, zenoh, got 'zmq'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {kind: zmq}
