# exit: 2
# error: agents.0.mapping.inputs.x_ref: 'controller.x' is driven already, by plant.x -> controller.x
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
      - {output: controller.omega_cmd, input: plant.omega_cmd}
    mapping: {inputs: {x_ref: controller.x}}
