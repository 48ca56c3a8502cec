# exit: 2
# error: agents.0.placement.random.seed: expected an integer
agents: [{kind: unicycle, count: 2, placement: {random: {seed: lucky}}}]
