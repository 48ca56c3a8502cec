# exit: 2
# error: --workers 0: expected a number of worker processes, 1 or more
# args: study {file} --out {tmp}/s --workers 0
scenario: configs/thesis/ch3_uniform_random.yaml
axes: [{key: timing.stop_time, values: [10, 20]}]
