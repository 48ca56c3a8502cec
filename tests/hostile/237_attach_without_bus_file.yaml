# exit: 2
# error: bus.json: no such file (not a zenoh run that is up, or its master ended it)
# args: attach {tmp}
name: not_used
