# exit: 2
# error: --auth
# args: router --listen tcp/127.0.0.1:0 --auth {here}/no_such_credentials.txt
{}
