# exit: 2
# error: agents.0.count: must be positive, got -3
agents: [{kind: unicycle, count: -3}]
