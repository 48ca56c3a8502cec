# exit: 2
# error: agents.0.connections: connections need 'components'
agents:
  - kind: unicycle
    positions: [[1, 2]]
    connections: [{output: plant.x, input: controller.x}]
