"""The learners' exact nearest-neighbour index (docs/model.md, "Distance and performance").

Three modules, imported one way only (``tests/test_layout.py`` checks it):

- ``search``: the compiled searches and the node table's layout; imports none of the others;
- ``build``: the compiled k-d tree build, which writes that node table: imports ``search``;
- ``index``: the grouped index the memories hold (``GroupedIndex``), which builds trees and asks
  the searches: imports both.
"""
