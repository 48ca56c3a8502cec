# exit: 2
# error: agents: is required
name: x
