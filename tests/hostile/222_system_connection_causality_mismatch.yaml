# exit: 2
# error: agents.0.connections.0.output: 'controller.x' is an input; a connection goes from an output to an input
agents:
  - kind: unicycle
    positions: [[1, 2], [3, 4]]
    components:
      - {name: controller, model: unicycle_controller}
      - {name: plant, model: unicycle_plant}
    connections:
      - {output: controller.x, input: plant.x}
