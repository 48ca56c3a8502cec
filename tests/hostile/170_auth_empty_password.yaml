# exit: 2
# error: empty password
# args: router --listen tcp/127.0.0.1:0 --auth {file}
# note: auth file
# users of the lab router
alice:
