# exit: 2
# error: fields.1: not a summary field: 'time_to_convergence'; did you mean 'time_to_converge'?
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch3_uniform_random.yaml
axes: [{key: agents.2.controller, values: [polar, projection]}]
fields: [cost_centroid_final, time_to_convergence]
