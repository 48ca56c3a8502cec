# exit: 2
# error: agents.0.connections.4.input: no component 'plnt'; did you mean 'plant'?
agents:
  - kind: unicycle
    positions: [[1, 2], [3, 4]]
    components:
      - {name: controller, model: unicycle_controller}
      - {name: plant, model: unicycle_plant}
    connections:
      - {output: plant.x, input: controller.x}
      - {output: plant.y, input: controller.y}
      - {output: plant.phi, input: controller.phi}
      - {output: controller.v_cmd, input: plant.v_cmd}
      - {output: controller.omega_cmd, input: plnt.omega_cmd}
