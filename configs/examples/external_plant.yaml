# The thesis team of ch3_uniform_random whose five unicycles are a vehicle model from another tool:
# a differential-drive plant (PythonFMU, FMI 2.0 Co-Simulation, its own variable names) with a
# first-order lag of each wheel motor (motor_tau) and wheel-speed limits (wheel_max), driven by
# hetcov's polar-law controller FMU. The agent is the system of the two (docs/systems.md).
#     python configs/examples/fmus/build.py
#     hetcov run configs/examples/external_plant.yaml
#     hetcov run configs/examples/external_plant.yaml --set agents.2.components.1.set.motor_tau=0
name: external_plant
region: {preset: square}
density: {kind: uniform, normalise: true}
agents:
  - kind: single_integrator
    positions: [[0.3, 8.6], [9.2, 8.9], [7, 0.2], [1.9, 0.6], [8.7, 1.5]]
    gains: {k: 6}
  - kind: double_integrator
    positions: [[4.2, 7.2], [2.3, 6.7], [1.6, 3.5], [7.4, 1.7], [0.7, 7.9]]
    gains: {k1: 3, k2: 2}
  - kind: unicycle
    positions: [[3.8, 6.1], [9.4, 0.2], [2.9, 4.7], [4.4, 8.7], [3.2, 4.5]]
    headings: [0, 0, 0, 0, 0]
    gains: {k3: 1, gamma: 3, h: 1}       # land on the controller's parameters of the same names
    controller: polar
    components:
      - {name: controller, model: unicycle_controller}
      - name: plant
        fmu: configs/examples/fmus/ExtDiffDrive.fmu
        set: {motor_tau: 0.3, wheel_max: 10.0, wheel_radius: 0.1, track: 0.3}   # |v| <= 1 m/s
        feedthrough: false               # it declares no output dependencies; none of its outputs
                                         # depends directly on an input
    connections:
      - {output: plant.pos_e, input: controller.x}
      - {output: plant.pos_n, input: controller.y}
      - {output: plant.yaw, input: controller.phi}
      - {output: controller.v_cmd, input: plant.cmd_speed}
      - {output: controller.omega_cmd, input: plant.cmd_yaw_rate}
    coupling: gauss-seidel               # the plant has no Model Exchange interface
    mapping:                             # the system's variables as component.variable
      inputs: {x_ref: controller.x_ref, y_ref: controller.y_ref, mass: controller.mass}
      outputs: {x: plant.pos_e, y: plant.pos_n, heading: plant.yaw, vx: null, vy: null}
      initial: {x0: plant.e0, y0: plant.n0, heading0: plant.yaw0}
timing:
  comm_step: 0.05
  outer_period: 0.05
  solver_step: 0.01
  stop_time: 120
  tolerance: 1.0e-2
  rest_tolerance: 1.0e-2
control: {mass_input: one, integration: exact, move: dynamics, agent_models: equations}
