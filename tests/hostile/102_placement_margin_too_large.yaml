# exit: 2
# error: no room is left 6 from the boundary
agents: [{kind: unicycle, count: 2, placement: {random: {margin: 6}}}]
