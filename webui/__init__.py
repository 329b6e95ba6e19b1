"""The browser dashboard: server-rendered pages, a few JSON endpoints of its own, static files.

The server mounts it (see ``webui.install``): ``pages.router`` (HTML), ``api.api_router`` (under
``/api``) and ``assets.mount(app)`` (``/static``).
"""
