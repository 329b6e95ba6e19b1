"""The impb-lab service: settings, storage, the run queue, the REST API, ``impb serve``.

The code is grouped in rooms by kind (docs/architecture.md, "The server's rooms"): ``http/`` the
plumbing, ``stores/`` what is kept, ``views/`` the read models, ``api/`` the routes; the factory,
commands, settings and errors stay at this level.

Nothing here runs at import: the engine, the settings and the app are built by factories
(``Settings.from_env``, ``make_engine``, ``create_app``) so tests and tools can configure them.
"""
