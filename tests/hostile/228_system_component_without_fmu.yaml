# exit: 2
# error: agents.0.components.1: give its FMU: 'fmu' (a file) or 'model' (one of hetcov's), one of the two
agents:
  - kind: unicycle
    positions: [[1, 2]]
    components: [{name: controller, model: unicycle_controller}, {name: plant}]
