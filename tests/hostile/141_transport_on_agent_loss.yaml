# exit: 2
# error: transport.on_agent_loss: expected one of continue, stop, got 'abort'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
transport: {on_agent_loss: abort}
