"""Which observers each controller needs (see :mod:`.schemas` for the parameters)."""

from .nodes import NODES

#: Observers a controller needs in the graph (the node table's ``observers``); the
#: launcher adds them when a scenario does not name them.
REQUIRED_OBSERVERS = {name: spec.observers for name, spec in NODES.items()
                      if spec.kind == 'controller' and spec.observers}
