# exit: 2
# error: axes.0.random: no integer lies between 0.2 and 0.8
# args: study {file} --out {tmp}/s
scenario: configs/thesis/ch3_uniform_random.yaml
axes: [{name: seed0, key: agents.0.placement.random.seed, random: {count: 3, low: 0.2, high: 0.8, integer: true}}]
