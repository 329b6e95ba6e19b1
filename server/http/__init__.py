"""HTTP plumbing: the pure ASGI middlewares and request checks every route shares (security
headers, body limits, the token gate, strict JSON, text and query checks).

They know requests, not data: they import ``server.errors``, ``server.settings`` and each other,
never a store (``server.stores``), a read model (``server.views``), a route (``server.api``) or
the database (``server.db``). What the gate needs to check a token is handed to it by the app
factory (``server.app``), so the plumbing stays testable without a database.
"""
