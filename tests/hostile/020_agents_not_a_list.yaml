# exit: 2
# error: agents: expected a list, got 3 (int)
agents: 3
