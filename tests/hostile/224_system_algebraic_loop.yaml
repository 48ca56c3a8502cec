# exit: 2
# error: agents.0.connections: algebraic loop:
# note: two controllers feeding each other: every output on the cycle depends directly on the input before it
agents:
  - kind: single_integrator
    positions: [[1, 2], [3, 4]]
    components:
      - {name: a, model: single_integrator_controller}
      - {name: b, model: single_integrator_controller}
      - {name: plant, model: single_integrator_plant}
    connections:
      - {output: a.vx_cmd, input: b.x}
      - {output: b.vx_cmd, input: a.x}
      - {output: plant.y, input: a.y}
      - {output: plant.y, input: b.y}
      - {output: a.vy_cmd, input: plant.vx_cmd}
      - {output: b.vy_cmd, input: plant.vy_cmd}
    mapping: {inputs: {x_ref: a.x_ref, y_ref: a.y_ref, mass: a.mass}, outputs: {x: plant.x, y: plant.y}, set: {b.x_ref: 0, b.y_ref: 0, b.mass: 1}}
