# A team with agents from another tool: two single integrators exported by PythonFMU (FMI 2.0
# Co-Simulation, foreign variable names, heading in degrees, no velocity outputs) next to our own
# unicycles. Build the example FMUs first:
#     python configs/examples/fmus/build.py
#     hetcov fmus inspect configs/examples/fmus/ExtSingleIntegrator.fmu     # what it offers
#     hetcov run configs/examples/external_pythonfmu.yaml
name: external_pythonfmu
density:
  kind: gaussian_mixture
  components: [{weight: 1.0, mean: [6.5, 6.0], sigma: 1.5}]
agents:
  - kind: single_integrator            # its outer law: setpoint = centroid
    count: 2
    positions: [[1.0, 1.5], [8.5, 2.0]]
    fmu: configs/examples/fmus/ExtSingleIntegrator.fmu
    gains: {k: 4.0}                    # contract gain, lands on the FMU's 'gain' through the mapping
    mapping:
      inputs:  {x_ref: u_x_target, y_ref: u_y_target}          # mass: not sent (no such input)
      outputs: {x: pos_x, y: pos_y, heading: {name: psi_deg, scale: deg}}   # vx, vy: derived
      parameters: {k: gain}
      initial: {x0: px0, y0: py0}
  - kind: unicycle                     # our own FMU
    count: 3
    positions: [[2.0, 8.0], [5.0, 9.0], [9.0, 8.5]]
    controller: polar
timing: {comm_step: 0.05, outer_period: 0.05, stop_time: 20}
