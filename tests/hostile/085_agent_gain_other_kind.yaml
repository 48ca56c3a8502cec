# exit: 2
# error: agents.0.gains.k1: not a gain of single_integrator; expected one of k (it is a double_integrator gain)
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    gains: {k1: 3}
