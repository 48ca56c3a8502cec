# exit: 2
# error: axes.0: axis 'depth' has no key and no generator uses it
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch5_nonconvex.yaml
axes: [{name: depth, values: [2, 4]}]
