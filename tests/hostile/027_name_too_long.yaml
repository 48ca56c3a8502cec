# exit: 2
# error: name: a run name has at most 100 characters
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
name: xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx
