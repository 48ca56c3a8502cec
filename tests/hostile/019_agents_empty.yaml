# exit: 2
# error: agents: needs at least one agent group
agents: []
