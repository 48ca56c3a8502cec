# exit: 2
# error: agents.0.count: expected an integer, got 'three' (str)
agents: [{kind: unicycle, count: three}]
