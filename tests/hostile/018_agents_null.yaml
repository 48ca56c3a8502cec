# exit: 2
# error: agents: is required, got null
agents: null
