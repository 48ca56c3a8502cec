# exit: 2
# error: figures.0.color: no axis named 'partition' (axes: depth)
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch5_nonconvex.yaml
axes: [{name: depth, values: [2, 4]}]
generate: [{generator: notch, args: {depth: depth, width: 3}}]
fields: [time_outside]
figures: [{kind: lines, field: time_outside, x: depth, color: partition}]
