# exit: 2
# error: axis: unknown key; did you mean 'axes'?
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch3_uniform_random.yaml
axis: [{key: agents.2.controller, values: [polar, projection]}]
