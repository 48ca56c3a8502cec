# exit: 2
# args: run {file} --out {tmp}/run --set agents.0.ssp={file}
# error: is not an SSP package (a zip holding SystemStructure.ssd and its FMUs)
agents:
  - kind: unicycle
    positions: [[1, 2]]
    ssp: placeholder.ssp
