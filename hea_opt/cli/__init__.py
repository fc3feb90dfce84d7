"""The ``hea-opt`` command line. Each ``cmd_*.py`` module here registers its subcommands."""
