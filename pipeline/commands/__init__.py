"""The sub-commands of the `pipeline` command line, one module each."""
