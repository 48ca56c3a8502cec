# exit: 2
# error: region.holes: holes need an 'exterior'
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
region: {holes: [[[4, 4], [5, 4], [5, 5]]]}
