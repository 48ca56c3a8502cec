# exit: 2
# error: agents.0.placement: give either 'positions' or 'placement', not both
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    placement: {random: {seed: 1}}
