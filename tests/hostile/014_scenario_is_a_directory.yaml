# exit: 2
# error: is a directory
# args: run {here} --out {tmp}/run
{}
