# exit: 2
# error: agents.0.kind: is required
agents: [{count: 2}]
