# exit: 2
# error: YAML syntax error
agents:
  - kind: unicycle
    positions: [[1, 2]
timing: {}
