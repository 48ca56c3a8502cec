# exit: 2
# error: control.partition: partition power needs agents.N.capability.sensing_radius
agents:
  - kind: single_integrator
    positions: [[1, 2], [3, 4]]
control: {partition: power}
