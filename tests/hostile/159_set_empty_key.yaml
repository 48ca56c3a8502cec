# exit: 2
# error: expected KEY.PATH=VALUE
# args: run {file} --out {tmp}/run --set =3
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
