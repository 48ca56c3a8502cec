# exit: 2
# error: random placement fits
agents: [{kind: unicycle, count: 1000}]
