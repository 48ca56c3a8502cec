# exit: 2
# error: scenario: no such file:
# args: study {file} --out {tmp}/s
scenario: no/such/scenario.yaml
axes: [{key: timing.stop_time, values: [10, 20]}]
