# exit: 2
# error: agents.0.controller: only unicycle agents have an inner-controller choice
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
    controller: polar
