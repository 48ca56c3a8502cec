# exit: 2
# error: agents.0.count: is required when no 'positions' are given
agents: [{kind: unicycle}]
