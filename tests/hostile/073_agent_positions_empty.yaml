# exit: 2
# error: agents.0.positions: is empty
agents:
  - kind: single_integrator
    positions: []
