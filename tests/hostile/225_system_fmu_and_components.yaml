# exit: 2
# error: agents.0.components: give one of fmu, ssp and components, not both fmu and components
agents:
  - kind: unicycle
    positions: [[1, 2]]
    fmu: some.fmu
    components: [{name: plant, model: unicycle_plant}]
