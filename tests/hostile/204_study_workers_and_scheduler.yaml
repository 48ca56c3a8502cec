# exit: 2
# error: --workers and --scheduler: give one
# args: study {file} --out {tmp}/s --workers 2 --scheduler tcp://127.0.0.1:9
scenario: configs/thesis/ch3_uniform_random.yaml
axes: [{key: timing.stop_time, values: [10, 20]}]
