"""The stores: what the service keeps and the rules for changing it (runs and experiments, the
queue, episode logs, checkpoints, worker logs, labels, tokens, the run list's query).

A public function takes the ``Database`` and opens its own transaction with
``Database.transaction`` (the one transaction scope), so a route calls it and never sees a
session; a helper that takes a ``Session`` composes inside a caller's transaction (another store
or a read model). Stores import ``server.db``, ``server.errors``, ``server.schemas`` and each
other, never a read model (``server.views``), a route (``server.api``) or the plumbing
(``server.http``).
"""
