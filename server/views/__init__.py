"""Read models: what the API computes from the stored runs (an experiment's curves and
histograms, the table and curves by cell, the claims, comparisons), each cached per use.

Views read the database through their own read transactions and may import the stores (the
lookups that raise the service's ``NotFound``, the run statuses, the stored-result checks) so
that a rule is written once; they never write and never import a route (``server.api``) or the
plumbing (``server.http``). Nothing in ``server.stores`` imports them.
"""
