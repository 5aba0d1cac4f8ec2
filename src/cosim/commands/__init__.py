"""The logic of the command line's commands, a module per command group; the argument
parsing is :mod:`cosim.cli`."""
