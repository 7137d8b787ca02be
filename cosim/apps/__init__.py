"""Applications built on the workbench (e.g. :mod:`cosim.apps.paper`, the paper's reproduction).

The workbench (the rest of :mod:`cosim`) never imports them; only the CLI dispatches to them.
"""
