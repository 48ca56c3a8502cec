# FMI 3.0 agents from pythonfmu3: a Co-Simulation FMU that works in a local east/north frame with its
# origin at world (2, 3) and yaw in degrees, and a Model Exchange-only FMU that hetcov integrates
# itself (RK4, solver_step below). Build the example FMUs first:
#     python configs/examples/fmus/build.py
#     hetcov run configs/examples/external_fmi3.yaml
name: external_fmi3
agents:
  - kind: single_integrator
    count: 2
    positions: [[1.0, 1.0], [9.0, 1.5]]
    fmu: configs/examples/fmus/ExtSiFmi3.fmu
    gains: {k: 3.0}
    mapping:
      inputs:
        x_ref: {name: target_e, offset: 2.0}        # world = FMU value + offset
        y_ref: {name: target_n, offset: 3.0}
      outputs:
        x: {name: east, offset: 2.0}
        y: {name: north, offset: 3.0}
        heading: {name: yaw_deg, scale: deg}
        vx: vel_e
        vy: vel_n
      parameters: {k: k_p}
      initial:                                      # the start values of its state outputs
        x0: {name: east, offset: 2.0}
        y0: {name: north, offset: 3.0}
  - kind: single_integrator
    count: 2
    positions: [[2.0, 9.0], [8.0, 8.5]]
    fmu: configs/examples/fmus/ExtSiMe.fmu
    gains: {k: 3.0}                                 # same name in the FMU: no mapping needed
    mapping:
      interface: model-exchange
      solver_step: 0.01
      inputs:  {x_ref: tx, y_ref: ty}
      outputs: {x: px, y: py, vx: der_px, vy: der_py}   # heading: held at heading0
      initial: {x0: px, y0: py}
timing: {comm_step: 0.05, outer_period: 0.05, stop_time: 20}
