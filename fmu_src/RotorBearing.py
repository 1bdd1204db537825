"""RotorBearing: the slave module of the RotorBearing FMU (resources/RotorBearing.py).

pythonfmu 0.7 imports this module once, then, for every instance, executes its source again
with the module's dict as globals and a fresh dict as locals, to find the Fmi2Slave subclass
among the names it binds; it keeps a list referencing every class found there, and it
releases the module's dict once more than it acquired it (``Py_DECREF`` of the borrowed
``PyModule_GetDict``).  So:

* the class lives in its own module, ``rotorbearing_slave`` (imported once, cached): each
  instance re-binds the same class instead of leaving a new copy behind (56 classes alive
  after 55 instances when the class was defined here, 8-17 KB per instance);
* each execution keeps one reference to the module's dict (``KEPT_GLOBALS``), which balances
  the extra release (with the class defined here, its new functions' ``__globals__`` did
  that by accident; without either, the dict is freed under the live module).
"""

import rotorbearing_slave as _slave

RotorBearing = _slave.RotorBearing
_slave.KEPT_GLOBALS.append(globals())
