# exit: 2
# error: agents.0.capability.speed: must be positive
agents:
  - kind: unicycle
    positions: [[1, 2], [3, 4]]
    capability: {speed: 0}
control: {partition: speed}
