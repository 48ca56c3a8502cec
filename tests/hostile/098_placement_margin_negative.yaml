# exit: 2
# error: agents.0.placement.random.margin: must be non-negative
agents: [{kind: unicycle, count: 2, placement: {random: {margin: -0.5}}}]
