"""The ``impb`` command and its worker-side sub-commands: parse, call, print."""
