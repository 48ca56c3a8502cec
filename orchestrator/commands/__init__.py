"""One module per `hetcov` subcommand: `register(subparsers)` adds its parser, `main(args)` runs it.

Each command imports the libraries it runs on inside its `main`: the CLI then starts in about 0.1 s
(`hetcov --help`, argument errors) instead of the 1.6 s that loading matplotlib, zenoh, fmpy and scipy
for every command would cost."""
