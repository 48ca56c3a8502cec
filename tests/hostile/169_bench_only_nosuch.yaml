# exit: 2
# error: --only nosuch: no benchmark suite matches; the suites are outer_step, fmu_step, cosim, lockstep
# args: bench --only nosuch
{}
