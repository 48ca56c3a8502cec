# exit: 2
# error: agents.0.gains.gamma: must be positive, got 0
agents:
  - kind: unicycle
    positions: [[1, 1], [2, 2]]
    gains: {gamma: 0}
