# exit: 2
# error: axes.0: give exactly one of values, range or random (got values, range)
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch3_uniform_random.yaml
axes: [{key: timing.stop_time, values: [10, 20], range: {start: 10, stop: 20, step: 5}}]
