"""Subcommands of the ``polarplane`` command line, one module each (see ``polarplane.cli``)."""
