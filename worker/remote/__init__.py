"""Work with a server from a compute node: the HTTP clients (the worker API's and the
notebook's ``Lab``), the agent loop that claims and runs, Slurm submission."""
