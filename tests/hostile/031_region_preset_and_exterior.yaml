# exit: 2
# error: region: give either 'preset' or 'exterior'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {preset: square, exterior: [[0, 0], [1, 0], [0, 1]]}
