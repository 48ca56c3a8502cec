# exit: 2
# error: zzz: unknown key (known: name, region
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 2]]
zzz: 1
