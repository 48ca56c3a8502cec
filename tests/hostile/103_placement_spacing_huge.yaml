# exit: 2
# error: at most
agents: [{kind: unicycle, count: 50, placement: {random: {min_spacing: 3}}}]
