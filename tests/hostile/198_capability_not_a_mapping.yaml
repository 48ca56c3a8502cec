# exit: 2
# error: agents.0.capability: expected a mapping
agents:
  - kind: unicycle
    positions: [[1, 2], [3, 4]]
    capability: 0.5
