# exit: 2
# error: agents.0.placement.random.min_spacing: must be non-negative, got -1
agents: [{kind: unicycle, count: 2, placement: {random: {min_spacing: -1}}}]
