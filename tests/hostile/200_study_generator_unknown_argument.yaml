# exit: 2
# error: generate.0.args.height: notch has no parameter 'height'; its parameters: depth, width, center, size
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch5_nonconvex.yaml
axes: [{name: depth, values: [2, 4]}]
generate: [{generator: notch, args: {depth: depth, height: 2}}]
