"""mosab: learning long-horizon exploration for multi-object search.

Subpackages: :mod:`mosab.sim` (the batched 2D world).  The command line is
:mod:`mosab.cli`; components are chosen by name through :mod:`mosab.registry`.
"""

__version__ = "0.1.0"
