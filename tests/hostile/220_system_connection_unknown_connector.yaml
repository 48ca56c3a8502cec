# exit: 2
# error: agents.0.connections.0.output: component 'plant' has no variable 'pos_x'; its outputs: x, y, heading, vx, vy, phi
agents:
  - kind: unicycle
    positions: [[1, 2], [3, 4]]
    components:
      - {name: controller, model: unicycle_controller}
      - {name: plant, model: unicycle_plant}
    connections:
      - {output: plant.pos_x, input: controller.x}
      - {output: plant.y, input: controller.y}
      - {output: plant.phi, input: controller.phi}
      - {output: controller.v_cmd, input: plant.v_cmd}
      - {output: controller.omega_cmd, input: plant.omega_cmd}
