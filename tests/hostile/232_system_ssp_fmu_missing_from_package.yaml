# exit: 2
# args: run {file} --out {tmp}/run --set agents.0.ssp={here}/missing_fmu.ssp
# error: agents.0.ssp: missing_fmu.ssp: component 'plant': its FMU resources/unicycle_plant.fmu is not in the package
# note: missing_fmu.ssp holds the SystemStructure.ssd of `hetcov fmus export-ssp unicycle` and only the controller's (empty) FMU
agents:
  - kind: unicycle
    positions: [[1, 2]]
    ssp: placeholder.ssp
