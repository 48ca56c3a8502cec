# exit: 2
# error: expected lines `user:password`, found none
# args: router --listen tcp/127.0.0.1:0 --auth {file}
# nobody

