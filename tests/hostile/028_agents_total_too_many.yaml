# exit: 2
# error: agents: 200000 agents in all
agents:
  - {kind: unicycle, count: 100000, placement: {random: {min_spacing: 0}}}
  - {kind: unicycle, count: 100000, placement: {random: {min_spacing: 0}}}
