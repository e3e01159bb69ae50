"""The command line: `workbench COMMAND`, one module per command with its arguments and its printing."""
