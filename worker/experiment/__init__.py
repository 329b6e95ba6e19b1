"""Experiments on this machine, no server needed: the paper's experiment (``impb reproduce``),
result directories, the claims check and the experiment's figures."""
