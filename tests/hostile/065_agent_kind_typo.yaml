# exit: 2
# error: agents.0.kind: expected one of single_integrator, double_integrator, unicycle, got 'unicycel'; did you mean 'unicycle'?
agents: [{kind: unicycel, count: 2}]
