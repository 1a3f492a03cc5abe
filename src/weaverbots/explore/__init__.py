"""The explorer: ``weaverbots explore``, the model in a web page on this machine.

Move a parameter and the completion-rate and time curves of the rules
compared redraw, computed on the fast engine; pick a trial and see its
behaviour chart and its animation (``weaverbots view``'s player); copy the
``weaverbots sweep`` line that gives the same numbers, or download them as
CSV. Built on Panel (``pip install 'weaverbots[explore]'``); this package is
the only one that imports it (and Bokeh). ``docs/explore.md`` says why Panel.

Modules:

* :mod:`.settings` - the inputs, checked as the command line checks them, and
  the sweep line of a view (no framework: testable without a browser);
* :mod:`.work` - what the page computes: the points in pieces, a trial's views;
* :mod:`.plots` - the two curves as Bokeh figures;
* :mod:`.app` - the page (Panel): inputs, views, the computation's flow;
* :mod:`.server` - serving it on 127.0.0.1.

Importing this package imports no framework: :func:`serve` does, when called.
"""

from .server import DEFAULT_PORT, ExploreError, serve
from .settings import Form, Settings, read_form

__all__ = ["serve", "Form", "Settings", "read_form", "ExploreError", "DEFAULT_PORT"]
