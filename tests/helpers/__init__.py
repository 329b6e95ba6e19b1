"""What the tests share besides fixtures: real processes and servers to start, clients, hand-built
inputs, test-only entry points (``python -m tests.helpers.worker_with``, ``...kill_at``).

Fixtures are in ``tests/fixtures/`` (plugins the root ``conftest.py`` registers) or in a
directory's ``conftest.py``; a test module imports helpers from here, never from another test
module or a conftest (``tests/test_layout.py``)."""
