# exit: 2
# error: agents.0.controller: expected one of polar, projection, simulink, got 'pid'
agents:
  - kind: unicycle
    positions: [[1, 1], [2, 2]]
    controller: pid
