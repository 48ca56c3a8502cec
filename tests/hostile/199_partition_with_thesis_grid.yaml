# exit: 2
# error: control.partition: partition speed needs control.integration: exact
agents:
  - kind: unicycle
    positions: [[1, 2], [3, 4]]
control: {partition: speed, integration: thesis-grid}
