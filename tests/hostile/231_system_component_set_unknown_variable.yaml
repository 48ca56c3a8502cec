# exit: 2
# error: agents.0.components.1.set.xx0: component 'plant': no variable 'xx0' in its FMU; did you mean 'x0'?
agents:
  - kind: unicycle
    positions: [[1, 2]]
    components:
      - {name: controller, model: unicycle_controller}
      - {name: plant, model: unicycle_plant, set: {xx0: 1}}
    connections:
      - {output: plant.x, input: controller.x}
      - {output: plant.y, input: controller.y}
      - {output: plant.phi, input: controller.phi}
      - {output: controller.v_cmd, input: plant.v_cmd}
      - {output: controller.omega_cmd, input: plant.omega_cmd}
