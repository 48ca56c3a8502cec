# exit: 2
# error: agents.0.placement.grid: unknown key (known: random)
agents: [{kind: unicycle, count: 2, placement: {grid: {}}}]
