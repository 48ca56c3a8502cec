# exit: 2
# error: no such file
# args: run {here}/no_such_scenario.yaml --out {tmp}/run
{}
