# exit: 2
# error: agents.0.gains.kk: not a gain of single_integrator; expected one of k
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    gains: {kk: 2}
