"""The impb-lab service: settings, storage, the run queue, the REST API, ``impb serve``.

Nothing here runs at import: the engine, the settings and the app are built by factories
(``Settings.from_env``, ``make_engine``, ``create_app``) so tests and tools can configure them.
"""
