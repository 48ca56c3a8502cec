# exit: 2
# error: agents.0.count: must be positive, got 0
agents: [{kind: unicycle, count: 0}]
