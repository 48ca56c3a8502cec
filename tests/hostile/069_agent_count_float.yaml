# exit: 2
# error: agents.0.count: expected an integer, got 2.5 (float)
agents: [{kind: unicycle, count: 2.5}]
