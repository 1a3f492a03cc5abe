"""Pictures of the model: views of one trial, and (later) the paper's figures.

The only package of weaverbots that uses matplotlib, and only inside
functions: importing it costs nothing. Modules:

* :mod:`.trace_view` - what the views draw, computed from a trace (NumPy only);
* :mod:`.chart` - the behaviour chart (Fig. 9) as PNG/SVG/PDF;
* :mod:`.html` - the animated, standalone HTML view (``view.html``, ``view.js``);
* :mod:`.animation` - the same animation as GIF/MP4;
* :mod:`.render` - :func:`render_view`, choosing by the file's extension;
* :mod:`.figures` - the paper's figures and the reproduction's own;
* :mod:`.drawing` - drawing a set of figures into a folder: only what
  changed, in worker processes;
* :mod:`.style` - colours, fonts and sizes shared by views and figures.
"""

from .render import VIEW_FORMATS, check_view_path, render_view

__all__ = ["VIEW_FORMATS", "check_view_path", "render_view"]
