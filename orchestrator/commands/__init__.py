"""One module per `hetcov` subcommand."""
