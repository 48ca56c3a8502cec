# exit: 2
# error: axes.0.values: two values have the same label '10'
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch3_uniform_random.yaml
axes: [{key: timing.stop_time, values: [10, 10]}]
