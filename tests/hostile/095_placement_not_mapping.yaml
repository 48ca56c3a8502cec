# exit: 2
# error: agents.0.placement: expected a mapping, got 'random' (str)
agents: [{kind: unicycle, count: 2, placement: random}]
