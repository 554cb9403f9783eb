"""One module per ``companion`` subcommand: HELP, add_arguments(parser), run(args) -> int."""
