# exit: 2
# error: agents.0: expected a mapping, got 'unicycle' (str)
agents: [unicycle]
